#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Volume IO (issue 20, docs/methods.md 2, compression): read and write throughput per format and compression, fovea
against SimpleITK and nibabel and the memory-copy floor, in the same run on the same files; the whole R5 job
(read, resample to 0.8 mm, write), plain and compressed, against SimpleITK's; fovea's peak memory against what
its volumes need.

Volumes: a real CT (tests/data/ct_head_promed0051.nrrd, int16) resampled to 0.7 mm (366 x 366 x 231, 62 MB as
int16), as int16 and as float; R5's output (256 x 256 x 240 float cosines, 63 MB: noise-like floats, which
deflate hardly shrinks). Throughput is MB of voxels (in the file's type) per second. fovea: the `read` or `write`
stage of fovea-volume-convert's --report (2 threads); SimpleITK: ReadImage / WriteImage in one warm process
(its default threads); nibabel: load + the array, save; floor: numpy copying the same bytes.

    build/bench-venv/bin/python tests/bench/io_bench.py --bin DIR [--runs N] [--smoke]
"""
import json
import os
import statistics
import sys
import time

import numpy as np

import benchlib

SCHEMA = 1
THREADS = 2
FORMATS = [("nrrd", ".nrrd", False), ("nrrd gzip", ".nrrd", True), ("nii.gz", ".nii.gz", True), ("mha zlib", ".mha", True)]


def median_time(fn, runs):
    times = []
    for i in range(runs + 1):
        t = time.perf_counter()
        fn()
        if i:  # the first is a warm-up
            times.append(time.perf_counter() - t)
    return benchlib.stats(times)


def fovea_stage(args, command, stage, report):
    """The median of a tool's --report stage over runs (after a warm-up)."""
    values = []
    for i in range(args.runs + 1):
        proc, _, rep = benchlib.run_tool_with_report(command + ["--report", report, "--quiet", "--threads", str(THREADS)], report)
        if proc.returncode != 0:
            raise RuntimeError(" ".join(command) + ": " + proc.stderr)
        if i:
            values.append(next(s["seconds"] for s in rep["stages"] if s["stage"] == stage))
    return benchlib.stats(values)


def make_volumes(args, work):
    b = args.bin
    vols = {}
    ct = os.path.join(work, "ct07.nrrd")
    ct_args = ["--spacing", "0.7"] if not args.smoke else ["--spacing", "3"]
    benchlib.run_measured([os.path.join(b, "resample-iso"), os.path.join(benchlib.ROOT, "tests", "data", "ct_head_promed0051.nrrd"),
                           "-o", ct, "--quiet", "--clamp", *ct_args])
    for pixel in ("int16", "float"):
        path = os.path.join(work, f"ct07-{pixel}.nrrd")
        benchlib.run_measured([os.path.join(b, "fovea-volume-convert"), ct, "-o", path, "--type", pixel, "--quiet"])
        vols[f"CT 0.7 mm {pixel}"] = path
    size = "256,256,64" if not args.smoke else "32,32,8"
    r5_in = os.path.join(work, "r5in.nrrd")
    benchlib.run_measured([os.path.join(b, "fovea-phantom"), "cosines", "--size", size, "--spacing", "0.8,0.8,3.0", "--seed", "1",
                           "--terms", "8", "--max-frequency", "0.45", "-o", r5_in, "--quiet"])
    r5_out = os.path.join(work, "r5out.nrrd")
    benchlib.run_measured([os.path.join(b, "resample-iso"), r5_in, "-o", r5_out, "--spacing", "0.8", "--quiet"])
    vols["R5 output float"] = r5_out
    return vols, r5_in


def throughput(args, work, vols):
    import nibabel as nib
    import SimpleITK as sitk
    rows = []
    for vol_name, source in vols.items():
        image = sitk.ReadImage(source)
        array = sitk.GetArrayFromImage(image)
        voxel_mb = array.nbytes / 1e6
        floor = median_time(lambda: np.copyto(np.empty_like(array), array), args.runs)
        for fmt_name, ext, compress in FORMATS:
            print(f"bench: io: {vol_name}, {fmt_name}", file=sys.stderr, flush=True)
            stem = os.path.join(work, f"{vol_name.replace(' ', '_')}-{fmt_name.replace(' ', '_')}")
            ours, theirs = stem + "-fovea" + ext, stem + "-sitk" + ext
            tool = os.path.join(args.bin, "fovea-volume-convert")
            pixel = "int16" if "int16" in vol_name else "float"
            write = fovea_stage(args, [tool, source, "-o", ours, "--type", pixel] + (["--compress"] if compress else []), "write",
                                os.path.join(work, "w.json"))
            read = fovea_stage(args, [tool, ours, "-o", os.path.join(work, "back.nrrd"), "--type", pixel], "read",
                               os.path.join(work, "r.json"))
            sitk_write = median_time(lambda: sitk.WriteImage(image, theirs, compress), args.runs)
            sitk_read_own = median_time(lambda: sitk.ReadImage(theirs), args.runs)
            sitk_read_ours = median_time(lambda: sitk.ReadImage(ours), args.runs)
            fovea_read_theirs = fovea_stage(args, [tool, theirs, "-o", os.path.join(work, "back.nrrd"), "--type", pixel], "read",
                                            os.path.join(work, "r2.json"))
            row = {"volume": vol_name, "format": fmt_name, "voxel_mb": voxel_mb,
                   "fovea": {"write": write, "read": read, "read_sitk_file": fovea_read_theirs, "bytes": os.path.getsize(ours)},
                   "sitk": {"write": sitk_write, "read": sitk_read_own, "read_fovea_file": sitk_read_ours, "bytes": os.path.getsize(theirs)},
                   "floor": floor}
            if ext == ".nii.gz":
                nib_path = stem + "-nibabel" + ext
                img = nib.Nifti1Image(array.transpose(), np.eye(4))
                row["nibabel"] = {"write": median_time(lambda: nib.save(img, nib_path), args.runs),
                                  "read": median_time(lambda: np.asanyarray(nib.load(nib_path).dataobj), args.runs),
                                  "read_fovea_file": median_time(lambda: np.asanyarray(nib.load(ours).dataobj), args.runs),
                                  "bytes": os.path.getsize(nib_path)}
            rows.append(row)
    return rows


SITK_JOB = """
import sys, time, SimpleITK as sitk
src, dst, compress, runs = sys.argv[1], sys.argv[2], sys.argv[3] == "1", int(sys.argv[4])
times = []
for i in range(runs + 1):
    t = time.perf_counter()
    img = sitk.ReadImage(src)
    sp, sz = img.GetSpacing(), img.GetSize()
    size = [int(round(sz[a] * sp[a] / 0.8)) for a in range(3)]
    out = sitk.Resample(img, size, sitk.Transform(), sitk.sitkLinear, img.GetOrigin(), (0.8, 0.8, 0.8), img.GetDirection(), 0.0,
                        sitk.sitkFloat32)
    sitk.WriteImage(out, dst, compress)
    if i:
        times.append(time.perf_counter() - t)
print(sorted(times)[len(times) // 2])
"""


def whole_jobs(args, work, r5_in):
    rows = []
    script = os.path.join(work, "sitk_job.py")
    with open(script, "w") as f:
        f.write(SITK_JOB)
    tool = os.path.join(args.bin, "fovea-volume-convert")
    inputs = {"plain NRRD": (r5_in, ".nrrd", False)}
    for name, ext in (("gzip NRRD", ".nrrd"), ("NIfTI .nii.gz", ".nii.gz")):
        path = os.path.join(work, "r5in-gz" + ext)
        benchlib.run_measured([tool, r5_in, "-o", path, "--compress", "--quiet"])
        inputs[name] = (path, ext, True)
    for name, (src, ext, compress) in inputs.items():
        print(f"bench: io: whole R5 job, {name}", file=sys.stderr, flush=True)
        ours, theirs = os.path.join(work, "job-fovea" + ext), os.path.join(work, "job-sitk" + ext)
        walls, rss = [], []
        report = os.path.join(work, "job.json")
        for i in range(args.runs + 1):
            # Through run_tool_with_report (a shell forks the tool): its peak RSS, not this Python process's.
            proc, wall, rep = benchlib.run_tool_with_report(
                [os.path.join(args.bin, "resample-iso"), src, "-o", ours, "--spacing", "0.8", "--quiet", "--threads", str(THREADS),
                 "--report", report] + (["--compress"] if compress else []), report)
            if proc.returncode != 0:
                raise RuntimeError(proc.stderr)
            if i:
                walls.append(wall)
                rss.append(rep["peak_rss_mib"])
        import subprocess
        sitk_s = float(subprocess.run([sys.executable, script, src, theirs, "1" if compress else "0", str(args.runs)],
                                      capture_output=True, text=True, check=True).stdout)
        rows.append({"input": name, "fovea_process": benchlib.stats(walls), "fovea_peak_rss_mib": max(rss),
                     "sitk_job": sitk_s, "fovea_bytes": os.path.getsize(ours), "sitk_bytes": os.path.getsize(theirs)})
    return rows


def volumes_needed(tool, rep):
    """MiB of the volumes a job must hold at once, as float: what it cannot do without."""
    voxels = lambda size: float(np.prod(size))
    n_in = voxels(rep["inputs"][0]["geometry"]["size"])
    if tool == "fovea-volume-convert":  # its output is its input
        return n_in * 4 / 2 ** 20
    if tool in ("fvr-project", "wavelet-preview"):  # the input and its padded half spectrum (complex float)
        p = rep["results"]["padded_size"]
        return (n_in * 4 + (p[0] // 2 + 1) * p[1] * p[2] * 8) / 2 ** 20
    if tool == "gradient-shade" and rep["outputs"][0]["path"].endswith(".nrrd"):  # three components per voxel
        return n_in * 4 * 4 / 2 ** 20
    return (n_in + voxels(rep["outputs"][0]["geometry"]["size"])) * 4 / 2 ** 20


def memory(args, work):
    """Each volume tool's peak RSS on 512 x 512 x 120 int16 against what its volumes need, and the same tool's
    peak on a 32^3 volume (its libraries and fixed buffers) to tell what the tool adds from what the process costs."""
    size = "512,512,120" if not args.smoke else "64,64,16"
    src, small = os.path.join(work, "mem-in.nrrd"), os.path.join(work, "mem-small.nrrd")
    phantom = os.path.join(args.bin, "fovea-phantom")
    benchlib.run_measured([phantom, "head", "--size", size, "--spacing", "0.5,0.5,1.5", "--type", "int16", "-o", src, "--quiet"])
    benchlib.run_measured([phantom, "head", "--size", "32,32,32", "--type", "int16", "-o", small, "--quiet"])
    nrrd, png = os.path.join(work, "mem-out.nrrd"), os.path.join(work, "mem-out.png")
    jobs = [("resample-iso to 0.7 mm, int16", ["resample-iso", "--spacing", "0.7", "--type", "int16"], nrrd),
            ("resample-iso to 0.7 mm, int16, gzip", ["resample-iso", "--spacing", "0.7", "--type", "int16", "--compress"], nrrd),
            ("rotate-scaled 10 degrees about z, int16", ["rotate-scaled", "--rotate", "0,0,10", "--type", "int16"], nrrd),
            ("rotate-scaled 100 degrees about z (a permutation first), int16", ["rotate-scaled", "--rotate", "0,0,100", "--type", "int16"], nrrd),
            ("fovea-volume-convert to int16 gzip", ["fovea-volume-convert", "--type", "int16", "--compress"], nrrd),
            ("fvr-project, one view (PNG)", ["fvr-project"], png),
            ("wavelet-preview, default levels (PNGs)", ["wavelet-preview"], png),
            ("gradient-shade --gradient-out (3 floats per voxel)", ["gradient-shade"], None),
            ("gradient-shade rendering, --iso 500 (PNG)", ["gradient-shade", "--iso", "500"], png)]
    rows = []
    report = os.path.join(work, "mem.json")

    def run(command, input_path, output):
        tool = os.path.join(args.bin, command[0])
        out_flag = ["--gradient-out", nrrd] if output is None else ["-o", output]
        full = [tool, input_path] + command[1:] + out_flag + ["--threads", str(THREADS), "--report", report, "--quiet"]
        proc, _, rep = benchlib.run_tool_with_report(full, report)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(full)}: {proc.stderr}")
        return rep

    for name, command, output in jobs:
        rep = run(command, src, output)
        base = run(command, small, output)["peak_rss_mib"]
        need = volumes_needed(command[0], rep)
        peak = rep["peak_rss_mib"]
        rows.append({"job": name, "peak_rss_mib": peak, "volumes_mib": need, "ratio": peak / need,
                     "small_volume_peak_mib": base, "added_ratio": (peak - base) / need})
    return rows


def chart(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = results["throughput"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    labels = [f"{r['volume']}\n{r['format']}" for r in rows]
    x = np.arange(len(rows))
    for ax, what in zip(axes, ("read", "write")):
        series = [("fovea", [r["voxel_mb"] / r["fovea"][what]["median"] for r in rows], "#c0392b"),
                  ("SimpleITK", [r["voxel_mb"] / r["sitk"][what]["median"] for r in rows], "#7f8c8d"),
                  ("nibabel", [r["voxel_mb"] / r["nibabel"][what]["median"] if "nibabel" in r else 0 for r in rows], "#bdc3c7")]
        for i, (name, values, color) in enumerate(series):
            ax.bar(x + (i - 1) * 0.27, values, 0.27, label=name, color=color)
        ax.plot(x, [r["voxel_mb"] / r["floor"]["median"] for r in rows], "k_", markersize=14, label="memcpy floor")
        ax.set_yscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels(labels, fontsize=6, rotation=60, ha="right")
        ax.set_ylabel(f"{what}, MB of voxels / s", fontsize=8)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Volume IO throughput (higher is better)" + (" [smoke]" if results["mode"] == "smoke" else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=95)
    plt.close(fig)


def fmt_ms(s):
    return f"{s * 1e3:.0f} ms" if s < 1 else f"{s:.2f} s"


def markdown(results, path, out_dir):
    rel = os.path.relpath(out_dir, os.path.dirname(os.path.abspath(path)))
    L = ["# Volume IO (docs/methods.md 2, compression)", "",
         "<!-- Generated by tests/bench/io_bench.py; do not edit by hand, re-run tests/bench/run --only io. -->", ""]
    if results["mode"] == "smoke":
        L += ["**Smoke run: small volumes, one run. The numbers below mean nothing.**", ""]
    L += ["```sh\ntests/bench/run --only io\n```", "", __doc__.split("\n\n")[1].replace("\n", " "), "",
          f"Median of {results['settings']['runs']} runs after a warm-up.", "",
          f"![throughput]({rel}/io_throughput.png)", "",
          "| volume | format | fovea write | SimpleITK write | fovea read | SimpleITK read | read ratio (SimpleITK / fovea) | "
          "fovea reads SimpleITK's file | SimpleITK reads fovea's | size fovea / SimpleITK | floor |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results["throughput"]:
        f, s = r["fovea"], r["sitk"]
        mbps = lambda t: f"{r['voxel_mb'] / t['median']:.0f} MB/s"
        L.append(f"| {r['volume']} | {r['format']} | {mbps(f['write'])} | {mbps(s['write'])} | {mbps(f['read'])} | {mbps(s['read'])} | "
                 f"{s['read']['median'] / f['read']['median']:.2f}x | {mbps(f['read_sitk_file'])} | {mbps(s['read_fovea_file'])} | "
                 f"{f['bytes'] / s['bytes']:.3f} | {mbps(r['floor'])} |")
    nib_rows = [r for r in results["throughput"] if "nibabel" in r]
    if nib_rows:
        L += ["", "nibabel on the same NIfTI (.nii.gz):", "", "| volume | nibabel write | nibabel read | nibabel reads fovea's | size fovea / nibabel |",
              "|---|---|---|---|---|"]
        for r in nib_rows:
            n = r["nibabel"]
            mbps = lambda t: f"{r['voxel_mb'] / t['median']:.0f} MB/s"
            L.append(f"| {r['volume']} | {mbps(n['write'])} | {mbps(n['read'])} | {mbps(n['read_fovea_file'])} | {r['fovea']['bytes'] / n['bytes']:.3f} |")
    L += ["", "## The whole R5 job", "",
          "resample-iso R5's input to 0.8 mm (fovea's default method, 2 threads), as one process, against SimpleITK's "
          "read + linear Resample + write in one warm Python process (interpreter start-up not counted, which favours it). "
          "Compressed rows read a compressed input and write a compressed output.", "",
          "| input and output | fovea process | SimpleITK job | ratio | fovea peak RSS | file size fovea / SimpleITK |",
          "|---|---|---|---|---|---|"]
    for r in results["whole_job"]:
        L.append(f"| {r['input']} | {fmt_ms(r['fovea_process']['median'])} | {fmt_ms(r['sitk_job'])} | "
                 f"{r['fovea_process']['median'] / r['sitk_job']:.2f}x | {r['fovea_peak_rss_mib']:.0f} MiB | {r['fovea_bytes'] / r['sitk_bytes']:.3f} |")
    L += ["", "## Peak memory", "", "Each tool on 512 x 512 x 120 int16 (0.5 x 0.5 x 1.5 mm, the head phantom), 2 threads: peak RSS "
          "(the report's `peak_rss_mib`, the whole process with its libraries), what its volumes need as float (input and "
          "output; fovea-volume-convert holds one, its output being its input; fvr-project and wavelet-preview the input and "
          "its padded half spectrum; --gradient-out the input and three components per voxel), and the same command on a "
          "32^3 volume: the libraries' code and fixed tables (ITK, GDCM, OpenImageIO's string table), which no volume size "
          "changes. \"added\" is (peak - that) / volumes: the memory the tool itself adds per volume byte.", "",
          "| job | peak RSS | volumes | peak / volumes | same tool on 32^3 | added / volumes |", "|---|---|---|---|---|---|"]
    for r in results["memory"]:
        L.append(f"| {r['job']} | {r['peak_rss_mib']:.0f} MiB | {r['volumes_mib']:.0f} MiB | {r['ratio']:.2f} | "
                 f"{r['small_volume_peak_mib']:.0f} MiB | {r['added_ratio']:.2f} |")
    L += ["", f"Run: {results['date']}, {results['machine'].get('cpu_model', '')}; "
          + ", ".join(f"{k} {v}" for k, v in results["versions"].items()), ""]
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(L))
    os.replace(path + ".tmp", path)


def main():
    args, out_dir, md = benchlib.part_arguments(__doc__, "io", "benchmarks_io.md", default_runs=5)
    os.makedirs(args.work, exist_ok=True)
    import nibabel
    import SimpleITK
    results = {"schema": SCHEMA, "mode": "smoke" if args.smoke else "full", "date": benchlib.now_iso(), "machine": benchlib.machine_info(),
               "versions": dict(benchlib.fovea_versions(args.bin, ["fovea-volume-convert"]), SimpleITK=SimpleITK.Version.VersionString(),
                                nibabel=nibabel.__version__, numpy=np.__version__),
               "settings": {"runs": args.runs, "threads": THREADS}}
    vols, r5_in = make_volumes(args, args.work)
    results["throughput"] = throughput(args, args.work, vols)
    results["whole_job"] = whole_jobs(args, args.work, r5_in)
    results["memory"] = memory(args, args.work)
    out_json = os.path.join(out_dir, "io_results.json")
    with open(out_json + ".tmp", "w") as f:
        json.dump(results, f, indent=1)
        f.write("\n")
    os.replace(out_json + ".tmp", out_json)
    chart(results, os.path.join(out_dir, "io_throughput.png"))
    markdown(results, md, out_dir)
    print(f"bench: wrote {md}", file=sys.stderr)


if __name__ == "__main__":
    main()
