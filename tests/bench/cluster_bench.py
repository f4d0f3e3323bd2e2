#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""How the Snakemake export scales with the number of inputs (issue 23): the time to export N inputs and
the time Snakemake needs to plan the exported workflow (`snakemake --dry-run`), against Snakemake's own
floor: a minimal Snakefile with the same number of jobs (one rule, one input file, `cp`), which is what
any workflow of N jobs costs this Snakemake. For reference, `fovea-pipeline run --dry-run` on the same
inputs (the direct batch's plan: headers read, memory estimated, outputs resolved).

The inputs are N symbolic links to one small real volume (the bundled MR EPI), so the measurement is of
the bookkeeping, not of the disk: every link's header is still opened and read.

usage: build/bench-venv/bin/python tests/bench/cluster_bench.py --bin DIR [--runs N] [--smoke]
"""
import json
import os
import shutil
import subprocess
import sys
import time

import benchlib

SCHEMA = "fovea-bench-cluster/1"
VOLUME = os.path.join(benchlib.ROOT, "tests", "data", "mr_epi_oblique_aniso_vox.nrrd")


def timed(command, cwd):
    start = time.perf_counter()
    proc = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"bench: cluster: {' '.join(command)} exited {proc.returncode}: {proc.stderr.strip()[-500:]}")
    return seconds


def make_inputs(work, n):
    links = os.path.join(work, "links")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(links)
    shutil.copy(VOLUME, os.path.join(work, "epi.nrrd"))
    for i in range(n):
        os.symlink("../epi.nrrd", os.path.join(links, f"scan{i:05d}.nrrd"))
    # Snakemake's floor: the same number of jobs in the smallest workflow that has them.
    floor = os.path.join(work, "floor")
    os.makedirs(floor)
    open(os.path.join(floor, "in.txt"), "w").close()
    with open(os.path.join(floor, "Snakefile"), "w") as f:
        f.write(f'N = [f"s{{i:05d}}" for i in range({n})]\n'
                'rule all:\n    input: expand("out/{s}.txt", s=N)\n'
                'rule one:\n    input: "in.txt"\n    output: "out/{s}.txt"\n    shell: "cp {input} {output}"\n')


def run_case(args, n):
    work = os.path.join(args.work, str(n))
    make_inputs(work, n)
    pipeline = os.path.join(args.bin, "fovea-pipeline")
    snakemake = os.path.join(os.path.dirname(sys.executable), "snakemake")
    export = [pipeline, "export", "--snakemake", "slice-interpolation", "--input", "links/*.nrrd", "--set", "output_dir=out",
              "-o", "batch"]
    times = {"export": [], "snakemake_dry_run": [], "snakemake_floor_dry_run": [], "run_dry_run": []}
    for _ in range(args.runs):
        shutil.rmtree(os.path.join(work, "batch"), ignore_errors=True)
        times["export"].append(timed(export, work))
        times["snakemake_dry_run"].append(timed([snakemake, "--dry-run", "--quiet"], os.path.join(work, "batch")))
        times["snakemake_floor_dry_run"].append(timed([snakemake, "--dry-run", "--quiet"], os.path.join(work, "floor")))
        times["run_dry_run"].append(timed([pipeline, "run", "slice-interpolation", "--input", "links/*.nrrd",
                                           "--set", "output_dir=out", "--dry-run"], work))
    with open(os.path.join(work, "batch", "workflow", "Snakefile")) as f:
        snakefile_lines = sum(1 for _ in f)
    with open(os.path.join(work, "batch", "config", "samples.tsv")) as f:
        rows = sum(1 for line in f if not line.startswith("#")) - 1
    shutil.rmtree(work, ignore_errors=True)
    return {"inputs": n, "snakefile_lines": snakefile_lines, "sample_sheet_rows": rows,
            "seconds": {k: benchlib.stats(v) for k, v in times.items()}}


def markdown(results, path):
    L = ["# Benchmark: the Snakemake export at scale", "",
         "`fovea-pipeline export --snakemake` for N inputs (symbolic links to the bundled MR EPI, every header read), "
         "and `snakemake --dry-run` planning the exported workflow, against Snakemake's floor: a minimal Snakefile "
         "with as many jobs (one rule, `cp`). `fovea-pipeline run --dry-run` is the direct batch's plan of the same "
         "inputs. Median of the runs, wall seconds. Regenerate: `tests/bench/run --only cluster`"
         + (" (this is a smoke run: small N, one run)" if results["mode"] == "smoke" else "") + ".", "",
         "| inputs | Snakefile lines | export | snakemake --dry-run | Snakemake's floor (same jobs) | run --dry-run |",
         "|---:|---:|---:|---:|---:|---:|"]
    for c in results["cases"]:
        s = c["seconds"]
        L.append(f"| {c['inputs']} | {c['snakefile_lines']} | {s['export']['median']:.2f} s | "
                 f"{s['snakemake_dry_run']['median']:.2f} s | {s['snakemake_floor_dry_run']['median']:.2f} s | "
                 f"{s['run_dry_run']['median']:.2f} s |")
    L += ["", "The Snakefile's length does not change with N (the inputs are the sample sheet). Planning time is "
          "Snakemake's: the difference to the floor is this workflow's per-job input functions, log and resources.", "",
          "Versions: " + ", ".join(f"{k} {v}" for k, v in results["versions"].items()), ""]
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(L))
    os.replace(path + ".tmp", path)


def main():
    args, out_dir, md = benchlib.part_arguments(__doc__, "cluster", "benchmarks_cluster.md", default_runs=3)
    args.bin = os.path.abspath(args.bin)  # the commands run in the work folder
    results = {"schema": SCHEMA, "mode": "smoke" if args.smoke else "full", "date": benchlib.now_iso(),
               "machine": benchlib.machine_info(),
               "versions": dict(benchlib.fovea_versions(args.bin, ["fovea-pipeline"]),
                                **benchlib.python_versions(("snakemake",))),
               "settings": {"runs": args.runs}, "cases": []}
    for n in ([100] if args.smoke else [100, 1000, 10000]):
        print(f"bench: cluster: {n} inputs", file=sys.stderr, flush=True)
        results["cases"].append(run_case(args, n))
    path = os.path.join(out_dir, "cluster_results.json")
    with open(path + ".tmp", "w") as f:
        json.dump(results, f, indent=1)
        f.write("\n")
    os.replace(path + ".tmp", path)
    markdown(results, md)
    print(f"bench: wrote {md}", file=sys.stderr)


if __name__ == "__main__":
    main()
