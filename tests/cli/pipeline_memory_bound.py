# SPDX-License-Identifier: GPL-3.0-or-later
"""fovea-pipeline's memory estimate bounds what a run really holds (issue 23).

usage: pipeline_memory_bound.py BIN DATA_DIR WORK

The estimate decides how many workers a batch starts and is what an exported workflow asks a cluster for
(Snakemake's mem_mb, SLURM's --mem): a cluster kills a job that exceeds its request, so an estimate below the
real peak is a failed job. Every bundled real volume and a tiny phantom (where the fixed costs dominate) go
through the two shipped pipelines on 1 and 8 threads (8 on any machine: the per-thread allowance is what the
second count tests); each run's peak RSS (getrusage, in its own report) must
stay at or below its memory_estimate_mib. The assertion is an inequality on one process's own measurement,
not a timing: it does not depend on the machine's load.
"""
import glob
import json
import os

from format_checks import BIN, DATA, WORK, check, finish, run

os.makedirs(WORK, exist_ok=True)
tiny = os.path.join(WORK, "tiny.nrrd")
r = run("fovea-phantom", "head", "--size", "16", "--spacing", "1,1,3", "-o", tiny)
check(r.returncode == 0, "fovea-phantom head --size 16 --spacing 1,1,3")
volumes = sorted(glob.glob(os.path.join(DATA, "*.nrrd")) + glob.glob(os.path.join(DATA, "*.mha"))) + [tiny]
check(len(volumes) >= 5, f"{len(volumes)} volumes to run")

worst = 0.0
for spec in ("slice-interpolation", "xray-preview"):
    for volume in volumes:
        for threads in (1, 8):
            r = run("fovea-pipeline", "run", spec, "--input", volume, "--set", "output_dir=" + os.path.join(WORK, "out"),
                    "--threads", str(threads), "--force", "--quiet", "--report", "-")
            name = f"{spec} {os.path.basename(volume)} --threads {threads}"
            if r.returncode != 0:
                check(False, f"{name}: exit {r.returncode}: {r.stderr.strip()}")
                continue
            entry = json.loads(r.stdout)["inputs"][0]
            peak = max(step.get("peak_rss_mib") or 0.0 for step in entry["steps"])
            estimate = entry["memory_estimate_mib"]
            worst = max(worst, peak / estimate)
            check(0 < peak <= estimate, f"{name}: peak RSS {peak:.1f} MiB <= estimate {estimate:.0f} MiB")
print(f"largest peak / estimate: {worst:.3f}")
finish()
