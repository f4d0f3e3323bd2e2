#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Label maps across thick slices (issue 19, docs/methods.md 4.8): resample-iso --labels against SimpleITK's
nearest neighbour and label-Gaussian interpolators, in the same run, on the same input.

Nested ellipsoids (4 labels, rotated, the smallest 6 x 5 x 3.5 mm) are sampled at voxel centres at
1 x 1 x T mm (T = 2, 3, 4, 6) and resampled to 1 mm (resample-iso --spacing 1; the peers onto the same grid).
Scored against the analytic shapes at the output's voxel centres: Dice per label (background left out) and its
mean, and each label's volume against the input's. Time: fovea, the resample-iso process (read + resample +
write); the peers, the Resample call and the whole job in one warm process (read, resample, write).

    build/bench-venv/bin/python tests/bench/labels_bench.py --bin DIR [--runs N] [--smoke]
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
FOVEA_METHODS = ["nearest", "linear", "cubic", "bspline3", "freq", "lanczos"]
DEFAULT = "bspline3"  # what --labels uses with --method auto (tools/label_map.cpp)
PEERS = [("sitk:nearest", "SimpleITK nearest neighbour"), ("sitk:label-gaussian", "SimpleITK label-Gaussian")]


def rotation(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


# label, centre mm, semi-axes mm, rotation about z; later ones are painted over earlier ones
SHAPES = [(1, (0, 0, 0), (40, 30, 35), 0.3), (2, (5, -3, 4), (24, 17, 21), -0.5), (3, (-6, 4, -5), (9, 7, 12), 1.0),
          (4, (14, 8, 9), (6, 5, 3.5), 0.2)]


def labels_at(points):
    out = np.zeros(points.shape[:-1], np.uint8)
    for label, centre, radii, angle in SHAPES:
        q = (points - np.asarray(centre, float)) @ rotation(angle)
        out[((q / np.asarray(radii, float)) ** 2).sum(-1) <= 1.0] = label
    return out


def grid_points(size, spacing, origin):
    axes = [np.arange(size[a]) * spacing[a] + origin[a] for a in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1)


def dice(a, b, label):
    x, y = a == label, b == label
    return 2.0 * float((x & y).sum()) / float(x.sum() + y.sum())


def score(out, truth, spacing_out, inp, spacing_in):
    labels = [s[0] for s in SHAPES]
    d = {str(l): dice(out, truth, l) for l in labels}
    v_in = {str(l): float((inp == l).sum()) * float(np.prod(spacing_in)) for l in labels}
    v_out = {str(l): float((out == l).sum()) * float(np.prod(spacing_out)) for l in labels}
    return {"dice": d, "mean_dice": statistics.mean(d.values()), "volume_in_mm3": v_in, "volume_out_mm3": v_out,
            "volume_ratio": {l: v_out[l] / v_in[l] for l in v_in}, "labels_out": sorted(int(x) for x in np.unique(out))}


def run_case(args, thick, work):
    import nrrd
    import SimpleITK as sitk

    extent = (60, 54, 60) if args.smoke else (100, 90, 100)
    size_in = (extent[0], extent[1], int(extent[2] / thick))
    spacing_in = (1.0, 1.0, float(thick))
    origin_in = (-extent[0] / 2 + 0.5, -extent[1] / 2 + 0.5, -extent[2] / 2 + thick / 2)
    inp = labels_at(grid_points(size_in, spacing_in, origin_in))
    case_dir = os.path.join(work, f"T{thick:g}")
    os.makedirs(case_dir, exist_ok=True)
    src = os.path.join(case_dir, "labels.nrrd")
    nrrd.write(src, inp, {"space": "left-posterior-superior", "space directions": np.diag(spacing_in),
                          "space origin": np.array(origin_in), "encoding": "raw"})
    results = []
    truth = None
    reference = None
    for method in FOVEA_METHODS:
        out = os.path.join(case_dir, f"fovea-{method}.nrrd")
        report = out + ".json"
        command = [os.path.join(args.bin, "resample-iso"), src, "-o", out, "--spacing", "1", "--labels", "--method",
                   "auto" if method == DEFAULT else method, "--threads", str(THREADS), "--report", report]
        walls, stages = [], []
        for run in range(args.runs + (0 if args.smoke else 1)):
            proc, wall, rep = benchlib.run_tool_with_report(command, report)
            if proc.returncode != 0:
                raise RuntimeError(f"{' '.join(command)}: {proc.stderr.strip()}")
            if args.smoke or run > 0:  # the first full-mode run warms the caches
                walls.append(wall)
                stages.append({st["stage"]: st["seconds"] for st in rep["stages"]}.get("resample") if rep else None)
        data, header = nrrd.read(out)
        spacing_out = np.diag(np.asarray(header["space directions"], float))
        if truth is None:
            truth = labels_at(grid_points(data.shape, spacing_out, np.asarray(header["space origin"], float)))
            reference = out
        entry = {"id": f"fovea:{method}", "label": f"fovea --labels --method {method}" +
                 (" (auto's, the default)" if method == DEFAULT else ""), "kind": "fovea",
                 "score": score(data, truth, spacing_out, inp, spacing_in),
                 "time": {"job": benchlib.stats(walls), "call": benchlib.stats([s for s in stages if s is not None])},
                 "output_type": str(data.dtype)}
        results.append(entry)
    image = sitk.ReadImage(src)
    ref = sitk.ReadImage(reference)
    for pid, label in PEERS:
        interp = sitk.sitkNearestNeighbor if pid == "sitk:nearest" else sitk.sitkLabelGaussian
        calls, jobs = [], []
        for run in range(args.runs + (0 if args.smoke else 1)):
            t0 = time.perf_counter()
            out_img = sitk.Resample(image, ref, sitk.Transform(), interp, 0, image.GetPixelID())
            call = time.perf_counter() - t0
            t0 = time.perf_counter()
            job_in = sitk.ReadImage(src)
            job_ref = sitk.ReadImage(reference)
            job_out = sitk.Resample(job_in, job_ref, sitk.Transform(), interp, 0, job_in.GetPixelID())
            sitk.WriteImage(job_out, os.path.join(case_dir, f"{pid.replace(':', '-')}.nrrd"))
            job = time.perf_counter() - t0
            if args.smoke or run > 0:
                calls.append(call)
                jobs.append(job)
        data = sitk.GetArrayFromImage(out_img).transpose(2, 1, 0)
        results.append({"id": pid, "label": label, "kind": "peer",
                        "score": score(data, truth, (1.0, 1.0, 1.0), inp, spacing_in),
                        "time": {"job": benchlib.stats(jobs), "call": benchlib.stats(calls)}})
    return {"thickness_mm": thick, "input_size": list(size_in), "output_size": list(truth.shape), "results": results}


def chart(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = results["cases"]
    fig, axes = plt.subplots(1, len(cases), figsize=(3.6 * len(cases) + 3.4, 3.6), squeeze=False)
    colours = {"fovea:nearest": "tab:gray", "fovea:linear": "tab:green", "fovea:cubic": "tab:blue",
               "fovea:bspline3": "tab:red", "fovea:freq": "tab:purple", "fovea:lanczos": "tab:brown",
               "sitk:nearest": "black", "sitk:label-gaussian": "tab:orange"}
    for ax, case in zip(axes[0], cases):
        for e in case["results"]:
            t = e["time"]["job"]["median"]
            ax.scatter([t], [e["score"]["mean_dice"]], color=colours.get(e["id"], "k"), s=60 if e["id"] == f"fovea:{DEFAULT}" else 25,
                       marker="*" if e["id"] == f"fovea:{DEFAULT}" else ("s" if e["kind"] == "peer" else "o"),
                       label=e["label"] if case is cases[0] else None)
        ax.set_xscale("log")
        ax.set_title(f"slices {case['thickness_mm']:g} mm -> 1 mm", fontsize=9)
        ax.set_xlabel("whole job, s (median)", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel("mean Dice (4 labels) vs the analytic shapes", fontsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", fontsize=7, frameon=False)
    fig.suptitle("Label maps: mean Dice against the time of the whole job" + (" [smoke]" if results["mode"] == "smoke" else ""),
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1 - 3.4 / (3.6 * len(cases) + 3.4), 0.93))
    fig.savefig(path, dpi=95)
    plt.close(fig)


def fmt_t(t):
    return "-" if t is None else (f"{t * 1e3:.0f} ms" if t < 1 else f"{t:.2f} s")


def markdown(results, path, out_dir):
    rel = os.path.relpath(out_dir, os.path.dirname(os.path.abspath(path)))
    L = ["# Label maps across thick slices (docs/methods.md 4.8)", "",
         "<!-- Generated by tests/bench/labels_bench.py; do not edit by hand, re-run tests/bench/run --only labels. -->", ""]
    if results["mode"] == "smoke":
        L += ["**Smoke run: a small grid, one thickness, one run. The numbers below mean nothing.**", ""]
    L += ["```sh\ntests/bench/run --only labels\n```", "",
          f"Nested ellipsoids (4 labels, rotated; the smallest {SHAPES[3][2][0]} x {SHAPES[3][2][1]} x "
          f"{SHAPES[3][2][2]} mm semi-axes) sampled at voxel centres at 1 x 1 x T mm and resampled to 1 mm by "
          "`resample-iso --labels --spacing 1` (each method) and by SimpleITK's Resample onto the same grid. Dice "
          "against the analytic shapes at the output's voxel centres; the background is left out of the mean. "
          "Time: fovea, the whole process (read, resample, write); SimpleITK, the whole job in one warm process "
          "(read, resample, write) and the Resample call alone. "
          f"Median of {results['settings']['runs']} runs after a warm-up; {THREADS} threads for fovea, SimpleITK's "
          "default. The default, `--method auto`, is bspline3 for labels.", "",
          f"![mean Dice against time]({rel}/labels_dice.png)", ""]
    ids = [e["id"] for e in results["cases"][0]["results"]]
    names = {e["id"]: e["label"] for e in results["cases"][0]["results"]}
    L += ["Mean Dice (best of each row in bold):", "",
          "| slices | " + " | ".join(names[i] for i in ids) + " |", "|---|" + "---|" * len(ids)]
    for c in results["cases"]:
        by = {e["id"]: e for e in c["results"]}
        best = max(e["score"]["mean_dice"] for e in c["results"])
        cells = [(f"**{by[i]['score']['mean_dice']:.4f}**" if by[i]["score"]["mean_dice"] >= best - 1e-12
                  else f"{by[i]['score']['mean_dice']:.4f}") for i in ids]
        L.append(f"| {c['thickness_mm']:g} mm | " + " | ".join(cells) + " |")
    L += ["", "Dice per label, the default against SimpleITK's label-Gaussian, and each label's volume after / before:", "",
          "| slices | label | fovea default Dice | label-Gaussian Dice | nearest Dice | fovea default volume ratio | "
          "label-Gaussian volume ratio |", "|---|---|---|---|---|---|---|"]
    for c in results["cases"]:
        by = {e["id"]: e for e in c["results"]}
        d, g, n = by[f"fovea:{DEFAULT}"]["score"], by["sitk:label-gaussian"]["score"], by["sitk:nearest"]["score"]
        for l in d["dice"]:
            L.append(f"| {c['thickness_mm']:g} mm | {l} | {d['dice'][l]:.4f} | {g['dice'][l]:.4f} | {n['dice'][l]:.4f} | "
                     f"{d['volume_ratio'][l]:.4f} | {g['volume_ratio'][l]:.4f} |")
    L += ["", "Times (whole job; call in brackets):", "", "| slices | " + " | ".join(names[i] for i in ids) + " |",
          "|---|" + "---|" * len(ids)]
    for c in results["cases"]:
        by = {e["id"]: e for e in c["results"]}
        L.append(f"| {c['thickness_mm']:g} mm | " + " | ".join(
            f"{fmt_t(by[i]['time']['job']['median'])} ({fmt_t((by[i]['time']['call'] or {}).get('median'))})" for i in ids) + " |")
    L += ["", "Observations (from the numbers above):", ""]
    for c in results["cases"]:
        by = {e["id"]: e for e in c["results"]}
        d, g = by[f"fovea:{DEFAULT}"], by["sitk:label-gaussian"]
        ratio = d["time"]["job"]["median"] / g["time"]["job"]["median"]
        L.append(f"- {c['thickness_mm']:g} mm: the default's mean Dice {d['score']['mean_dice']:.4f} against label-Gaussian's "
                 f"{g['score']['mean_dice']:.4f} ({d['score']['mean_dice'] - g['score']['mean_dice']:+.4f}), whole job "
                 f"{ratio:.2f}x label-Gaussian's; output labels {d['score']['labels_out']}.")
    losses = []
    for c in results["cases"]:
        by = {e["id"]: e for e in c["results"]}
        d = by[f"fovea:{DEFAULT}"]["score"]["dice"]
        for peer in ("sitk:nearest", "sitk:label-gaussian"):
            for l, v in by[peer]["score"]["dice"].items():
                if d[l] < v - 1e-12:
                    losses.append(f"{c['thickness_mm']:g} mm label {l}: {d[l]:.4f} against {by[peer]['label']}'s {v:.4f}")
    L.append("- Labels where the default's Dice is below a peer's: " + ("; ".join(losses) if losses else "none") + ".")
    L += ["", "No real segmentation shipped in a Debian or PyPI package was benchmarked here yet.", "",
          f"Run: {results['date']}, {results['machine'].get('cpu_model', '')}; "
          + ", ".join(f"{k} {v}" for k, v in results["versions"].items()), ""]
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(L))
    os.replace(path + ".tmp", path)


def main():
    args, out_dir, md = benchlib.part_arguments(__doc__, "labels", "benchmarks_labels.md", default_runs=5)
    import SimpleITK

    results = {"schema": SCHEMA, "mode": "smoke" if args.smoke else "full", "date": benchlib.now_iso(),
               "machine": benchlib.machine_info(),
               "versions": dict(benchlib.fovea_versions(args.bin, ["resample-iso"]),
                                SimpleITK=SimpleITK.Version.VersionString()),
               "settings": {"runs": args.runs, "threads": THREADS, "default": DEFAULT}, "cases": []}
    for thick in ([4] if args.smoke else [2, 3, 4, 6]):
        print(f"bench: labels: slices {thick} mm", file=sys.stderr, flush=True)
        results["cases"].append(run_case(args, thick, args.work))
    with open(os.path.join(out_dir, "labels_results.json") + ".tmp", "w") as f:
        json.dump(results, f, indent=1)
        f.write("\n")
    os.replace(os.path.join(out_dir, "labels_results.json") + ".tmp", os.path.join(out_dir, "labels_results.json"))
    chart(results, os.path.join(out_dir, "labels_dice.png"))
    markdown(results, md, out_dir)
    print(f"bench: wrote {md}", file=sys.stderr)


if __name__ == "__main__":
    main()
