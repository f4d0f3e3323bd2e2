#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""fovea's one benchmark (issue 9): every reference case of docs/methods.md 5 for every method of every tool, with
the peers in the same run, then one results JSON, the overview chart and docs/benchmarks.md.

Run through tests/bench/run (it builds Release and makes the Python environment):
    tests/bench/run [--smoke] [--only PART,...] [--runs N]

Parts, in order (each is a script of this folder, run in its own process, writing its own JSON and charts):
    resample   R1a, R1b, R2, R5: resample-iso, SimpleITK linear/B-spline/Lanczos, scipy.signal.resample, FFTW floor
    fvr        R3: fvr-project (each interpolation and padding), its ray sum, RTK's Joseph projector
    wavelet    R3 views: wavelet-preview (first preview, full) against plain fvr-project
    gradient   R4: every gradient estimator on Marschner-Lobb, angular error against cost
    rotate     rotate-scaled against SimpleITK linear/B-spline/Lanczos on a band-limited object
    stability  where each method fails: Gibbs, wrap-around, FVR padding, chirp-z length, shear near 180 degrees...
    realscan   R6: leave slices out of real thin-slice CT/MR scans, resample-iso against SimpleITK and scipy
    labels     label maps across thick slices: resample-iso --labels against SimpleITK nearest / label-Gaussian
    io         volume IO: read/write throughput per format and compression, the whole R5 job, peak memory
A part that fails is recorded and the others still run; the command then exits 1.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import benchlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = benchlib.ROOT

PARTS = {
    "resample": {"script": "resample_bench.py", "json": "resample_results.json", "markdown": "benchmarks_resample.md",
                 "runs": True, "what": "R1a, R1b, R2, R5 slice interpolation (resample-iso) against SimpleITK and scipy"},
    "fvr": {"script": "fvr_bench.py", "json": "fvr_results.json", "markdown": "benchmarks_fvr.md", "runs": True,
            "what": "R3 X-ray projection (fvr-project) against its ray sum and RTK's Joseph projector"},
    "wavelet": {"script": "wavelet_bench.py", "json": "wavelet_results.json", "markdown": "benchmarks_wavelet.md",
                "runs": True, "what": "R3 progressive previews (wavelet-preview) against plain fvr-project"},
    "gradient": {"script": "gradient_bench.py", "json": "gradient.json", "markdown": "benchmarks_gradient.md",
                 "runs": True, "what": "R4 gradient estimators (gradient-shade's) on Marschner-Lobb"},
    "rotate": {"script": "rotate_bench.py", "json": "rotate.json", "markdown": None, "runs": True,
               "what": "scaled rotation (rotate-scaled) against SimpleITK resampling"},
    "stability": {"script": "stability_bench.py", "json": "stability.json", "markdown": "stability.md", "runs": False,
                  "what": "the stability map: where each method fails and how badly"},
    "realscan": {"script": "realscan_bench.py", "json": "realscan_results.json", "markdown": "benchmarks_realscan.md",
                 "runs": True, "what": "R6 leave-slices-out on real thin-slice scans (resample-iso) against SimpleITK "
                                       "and scipy"},
    "labels": {"script": "labels_bench.py", "json": "labels_results.json", "markdown": "benchmarks_labels.md",
               "runs": True, "what": "label maps across thick slices (resample-iso --labels) against SimpleITK's nearest "
                                     "neighbour and label-Gaussian"},
    "io": {"script": "io_bench.py", "json": "io_results.json", "markdown": "benchmarks_io.md", "runs": True,
           "chart": ("io_throughput.png", "Volume IO: read and write throughput per format and compression, fovea against "
                     "SimpleITK, nibabel and the memory-copy floor (the whole R5 job and peak memory: "
                     "[benchmarks_io.md](benchmarks_io.md))"),
           "what": "volume IO (every tool's read and write): throughput per format and compression against SimpleITK, "
                   "nibabel and the memory-copy floor; the whole R5 job; peak memory"},
    "cluster": {"script": "cluster_bench.py", "json": "cluster_results.json", "markdown": "benchmarks_cluster.md",
                "runs": True, "what": "the Snakemake export at 100 to 10 000 inputs: export and snakemake --dry-run "
                                      "against Snakemake's floor for as many jobs"},
}


def part_command(name, args, out_dir, md_dir):
    part = PARTS[name]
    cmd = [sys.executable, os.path.join(HERE, part["script"])]
    if name == "gradient":
        cmd += ["--build", os.path.dirname(os.path.abspath(args.bin))]
    else:
        cmd += ["--bin", args.bin]
    cmd += ["--out", out_dir]
    if part["markdown"]:
        cmd += ["--markdown", os.path.join(md_dir, part["markdown"])]
    if args.smoke:
        cmd.append("--smoke")
    elif args.runs and part["runs"]:
        cmd += ["--runs", str(args.runs)]
    if args.quiet_wait is not None and name in ("resample", "fvr", "realscan"):
        cmd += ["--quiet-wait", str(args.quiet_wait)]
    return cmd


def run_parts(args, out_dir, md_dir):
    record = {}
    for name in args.only:
        cmd = part_command(name, args, out_dir, md_dir)
        print(f"bench: [{name}] {' '.join(os.path.relpath(c, ROOT) if os.path.isabs(c) else c for c in cmd)}",
              file=sys.stderr, flush=True)
        start = time.perf_counter()
        code = subprocess.run(cmd, cwd=ROOT).returncode
        seconds = time.perf_counter() - start
        record[name] = {"command": " ".join(os.path.relpath(c, ROOT) if os.path.isabs(c) and c.startswith(ROOT) else c
                                            for c in cmd),
                        "exit_code": code, "seconds": round(seconds, 1), "results": PARTS[name]["json"]}
        print(f"bench: [{name}] {'done' if code == 0 else 'FAILED (exit %d)' % code} in {seconds:.0f} s",
              file=sys.stderr, flush=True)
    return record


# ---------------------------------------------------------------------------------------------------
# One list of measurements, whatever part made them


def measurement(part, case, method, kind, time_stats, time_what, error, error_what, peak_rss_mib=None, **extra):
    m = {"part": part, "case": case, "method": method, "kind": kind, "time_s": time_stats, "time_what": time_what,
         "error": error, "error_what": error_what, "peak_rss_mib": peak_rss_mib}
    m.update(extra)
    return m


def stat_of(median, lo=None, hi=None, n=None):
    return {"median": median, "min": lo if lo is not None else median, "max": hi if hi is not None else median, "n": n}


def from_resample(d):
    out = []
    for case_id, case in d.get("cases", {}).items():
        for r in case.get("results", []):
            t = r.get("time") or {}
            e = r.get("error") or {}
            if not t or "rel_rms" not in e:
                continue
            out.append(measurement("resample", case_id, r["label"], r["kind"],
                                   {k: t.get(k) for k in ("median", "min", "max", "n")},
                                   "resampling, s (the tool's resample stage; a peer's Execute())", e["rel_rms"],
                                   "relative RMS error vs the analytic function", r.get("peak_rss_mib"),
                                   threads=r.get("threads"), interior_error=e.get("interior_rel_rms")))
    return out


def from_fvr(d):
    out = []
    for size, sr in d.get("sizes", {}).items():
        accuracy = {(a["method"], a["view"]): a for a in sr.get("accuracy", [])}
        for sp in sr.get("speed", []):
            acc = accuracy.get((sp["method"], "oblique")) or accuracy.get((sp["method"], "x"))
            t = sp.get("per_view_s") or {}
            if not t or acc is None:
                continue
            kind = "peer" if sp["method"].startswith(("rtk", "numpy")) else "fovea"
            one_time = (sp.get("one_time_s") or {}).get("median") if isinstance(sp.get("one_time_s"), dict) else None
            out.append(measurement("fvr", f"R3 {size}^3", sp["method"], kind,
                                   {k: t.get(k) for k in ("median", "min", "max", "n")},
                                   "per view after the one-time 3-D FFT, s", acc["rel_rms"],
                                   f"relative RMS error vs the exact projection ({acc['view']} view)",
                                   sp.get("peak_rss_mib"), one_time_s=one_time))
    return out


def from_wavelet(d):
    out = []
    for c in d.get("cases", []):
        for key, label in (("plain_view_s", "plain fvr-project view"), ("first_preview_s", "first preview (level M)"),
                           ("full_s", "full progressive")):
            rng = c.get({"plain_view_s": "plain_range", "first_preview_s": "first_range", "full_s": "full_range"}[key])
            out.append(measurement("wavelet", f"R3 {c['size']}^3 {c['wavelet']}", label, "fovea",
                                   stat_of(c[key], *(rng or [None, None]), n=d.get("runs")),
                                   "per view with the spectrum cached, s", None, None))
    return out


def from_gradient(d):
    out = []
    for run in d.get("runs", []):
        for e in run.get("estimators", []):
            ns = 1e-9
            out.append(measurement("gradient", f"R4 {run['size']}^3", e["label"], "fovea",
                                   stat_of(e["value_gradient_ns"] * ns, e.get("value_gradient_ns_min", e["value_gradient_ns"]) * ns,
                                           e.get("value_gradient_ns_max", e["value_gradient_ns"]) * ns, run.get("runs")),
                                   "value + gradient per point, s (one thread, CPU time)", e["mean_deg"],
                                   "mean angle to the analytic gradient, degrees", p95_deg=e.get("p95_deg")))
    return out


def from_rotate(d):
    out = []
    for name, m in d.get("methods", {}).items():
        kind = "fovea" if name.startswith("fovea") else "peer"
        out.append(measurement("rotate", "rotation 30 deg, scale 1.2", name, kind,
                               stat_of(m["seconds_median"], m.get("seconds_min"), m.get("seconds_max"), m.get("runs_done")),
                               "resampling, s", m["rms_relative"], "RMS error / object bound vs the analytic object",
                               m.get("peak_rss_mib")))
    return out


EXTRACT = {"resample": from_resample, "fvr": from_fvr, "wavelet": from_wavelet, "gradient": from_gradient,
           "rotate": from_rotate}


def collect(out_dir, parts_run, args):
    results = {"schema": "fovea-bench/1", "date": benchlib.now_iso(), "smoke": args.smoke,
               "command": "tests/bench/run" + (" --smoke" if args.smoke else "") +
                          (f" --only {','.join(args.only)}" if args.only != list(PARTS) else ""),
               "machine": benchlib.machine_info(), "load_average_end": benchlib.load_average(),
               "versions": dict(benchlib.fovea_versions(args.bin, []), **benchlib.python_versions()),
               "parts": {}, "measurements": [], "zones": []}
    previous = {}
    path = os.path.join(out_dir, "results.json")
    if os.path.exists(path):
        try:
            previous = json.load(open(path)).get("parts", {})
        except (OSError, ValueError):
            previous = {}
    for name, part in PARTS.items():
        file = os.path.join(out_dir, part["json"])
        if not os.path.exists(file):
            continue
        data = json.load(open(file))
        entry = dict(parts_run.get(name) or previous.get(name) or {"command": "(not run by tests/bench/run)"})
        entry.update({"results": part["json"], "date": data.get("date"), "smoke": data.get("smoke"),
                      "ran_now": name in parts_run, "what": part["what"]})
        results["parts"][name] = entry
        if name in EXTRACT:
            results["measurements"] += EXTRACT[name](data)
        if name == "stability":
            results["zones"] = data.get("zones", [])
    with open(path + ".tmp", "w") as f:
        json.dump(results, f, indent=1)
        f.write("\n")
    os.replace(path + ".tmp", path)
    return results


# ---------------------------------------------------------------------------------------------------
# Overview chart and markdown


def pareto_front(points):
    """Indices of the points no other point beats in both time and error."""
    front = []
    for i, (t, e) in enumerate(points):
        if not any((t2 <= t and e2 <= e) and (t2 < t or e2 < e) for j, (t2, e2) in enumerate(points) if j != i):
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def chart_overview(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = []
    for m in results["measurements"]:
        if m["error"] is not None and m["time_s"]["median"] and m["case"] not in cases:
            cases.append(m["case"])
    if not cases:
        return False
    cols = 3
    rows = (len(cases) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows), squeeze=False)
    for ax, case in zip(axes.ravel(), cases):
        ms = [m for m in results["measurements"] if m["case"] == case and m["error"] is not None and m["time_s"]["median"]]
        pts = [(m["time_s"]["median"], max(m["error"], 1e-9)) for m in ms]
        for m, (t, e) in zip(ms, pts):
            colour = "tab:red" if m["kind"] == "fovea" else "tab:gray"
            lo, hi = m["time_s"]["min"] or t, m["time_s"]["max"] or t
            ax.errorbar([t], [e], xerr=[[t - lo], [hi - t]], fmt="o", color=colour, ms=4, capsize=2, lw=0.8)
            ax.annotate(m["method"].replace("fovea:", "").replace("fovea_", ""), (t, e), fontsize=6, xytext=(3, 2),
                        textcoords="offset points")
        front = pareto_front(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "-", color="tab:red", alpha=0.35, lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(case, fontsize=9)
        ax.set_xlabel(ms[0]["time_what"], fontsize=7)
        ax.set_ylabel(ms[0]["error_what"], fontsize=7)
        ax.grid(True, which="both", alpha=0.25)
    for ax in axes.ravel()[len(cases):]:
        ax.axis("off")
    fig.suptitle("error against time, every method and peer (red: fovea, grey: peers; bars: min-max; line: Pareto front)"
                 + (" [smoke: tiny sizes, no speed judgement]" if results["smoke"] else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def fmt_s(t):
    if t is None:
        return "-"
    if t < 1e-6:
        return f"{t * 1e9:.0f} ns"
    if t < 1e-3:
        return f"{t * 1e6:.1f} us"
    if t < 1:
        return f"{t * 1e3:.1f} ms"
    return f"{t:.2f} s"


def fmt_e(e):
    return "-" if e is None else f"{e:.3g}"


def write_markdown(results, path, charts_rel):
    v = results["versions"]
    mach = results["machine"]
    lines = ["# Benchmarks: speed against accuracy", "",
             "Generated by `tests/bench/run` (tests/bench/bench_all.py) from "
             f"[{charts_rel}/results.json]({charts_rel}/results.json); do not edit by hand.", "",
             "## How to run", "",
             "```", "tests/bench/run                 # builds Release, makes build/bench-venv, runs every part (about 1.5 h)",
             "tests/bench/run --only fvr,rotate  # some parts; the others' committed results stay in results.json",
             "tests/bench/run --smoke         # tiny sizes, one run each, into build/bench-smoke (CI: checks it runs)", "```", "",
             "Each timing is the median of 5 or more runs after a warm-up (min and max beside it), on 2 threads "
             "unless said otherwise; errors are against analytic ground truth computed by the scripts in float64, not "
             "by fovea. A method slower than the part's slow limit is run fewer times (the part's own page says which).", "",
             "## Machine and versions", "",
             f"- {mach.get('cpu_model')} ({mach.get('logical_cpus')} logical CPUs), {mach.get('memory_gib')} GiB, "
             f"{mach.get('platform')}",
             "- " + ", ".join(f"{k} {val}" for k, val in v.items()), "",
             "## Parts", "", "| part | what | results | page | ran | seconds | exit |", "|---|---|---|---|---|---|---|"]
    for name, p in results["parts"].items():
        page = PARTS[name]["markdown"]
        lines.append(f"| {name} | {p['what']} | [{p['results']}]({charts_rel}/{p['results']}) | "
                     + (f"[{page}]({page})" if page else "-") +
                     f" | {p.get('date') or '-'} | {p.get('seconds', '-')} | {p.get('exit_code', '-')} |")
    for name, p in results["parts"].items():
        if PARTS[name].get("chart"):
            chart, caption = PARTS[name]["chart"]
            lines += ["", f"### {name}", "", f"![{name}]({charts_rel}/{chart})", "", caption]
    lines += ["", "## Error against time, every case", "",
              f"![error against time per case]({charts_rel}/overview_pareto.png)", "",
              "Red: fovea's methods; grey: the peers (SimpleITK/ITK, scipy, RTK). The line joins the Pareto front: "
              "the methods no other method beats in both time and error.", ""]
    cases = []
    for m in results["measurements"]:
        if m["case"] not in cases:
            cases.append(m["case"])
    for case in cases:
        ms = [m for m in results["measurements"] if m["case"] == case]
        lines += [f"### {case}", "", f"Time: {ms[0]['time_what']}. Error: {ms[0]['error_what'] or '-'}.", "",
                  "| method | kind | time (median) | min-max | runs | error | peak RSS MiB |", "|---|---|---|---|---|---|---|"]
        for m in sorted(ms, key=lambda m: (m["time_s"]["median"] or 0)):
            t = m["time_s"]
            rss = m.get("peak_rss_mib")
            lines.append(f"| {m['method']} | {m['kind']} | {fmt_s(t['median'])} | {fmt_s(t['min'])}-{fmt_s(t['max'])} | "
                         f"{t.get('n') or '-'} | {fmt_e(m['error'])} | {'-' if rss is None else f'{rss:.0f}'} |")
        lines.append("")
    if results["zones"]:
        lines += ["## Failure zones the tools warn about", "",
                  "From the stability map ([stability.md](stability.md)); the tools print these warnings (one line on "
                  "stderr, and in `--report`) with these thresholds.", "",
                  "| zone | tool | condition | threshold | warning |", "|---|---|---|---|---|"]
        for z in results["zones"]:
            lines.append(f"| {z['id']} | {z['tool']} | {z['condition']} | {z.get('threshold')} | {z.get('warning', '')} |")
        lines.append("")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(lines))
    os.replace(path + ".tmp", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "release", "bin"))
    ap.add_argument("--smoke", action="store_true", help="tiny sizes, one run each, no speed judgement (CI)")
    ap.add_argument("--only", help="comma-separated parts: " + ",".join(PARTS))
    ap.add_argument("--runs", type=int, help="timed runs per measurement (each part's default otherwise, >= 5)")
    ap.add_argument("--quiet-wait", type=float, help="resample and fvr parts: wait at most this many seconds for a "
                    "quiet machine before each case (their default: 300)")
    ap.add_argument("--collect-only", action="store_true", help="only rebuild results.json, the chart and the markdown")
    args = ap.parse_args()
    args.only = [p.strip() for p in args.only.split(",")] if args.only else list(PARTS)
    unknown = [p for p in args.only if p not in PARTS]
    if unknown:
        sys.exit(f"bench: unknown part {unknown[0]} (parts: {', '.join(PARTS)})")
    if args.runs is not None and args.runs < 5 and not args.smoke:
        print("bench: warning: fewer than 5 runs per measurement: the medians are not the documented ones", file=sys.stderr)
    out_dir = os.path.join(ROOT, "build", "bench-smoke") if args.smoke else os.path.join(ROOT, "docs", "benchmarks")
    md_dir = out_dir if args.smoke else os.path.join(ROOT, "docs")
    os.makedirs(out_dir, exist_ok=True)
    parts_run = {} if args.collect_only else run_parts(args, out_dir, md_dir)
    results = collect(out_dir, parts_run, args)
    chart_overview(results, os.path.join(out_dir, "overview_pareto.png"))
    write_markdown(results, os.path.join(md_dir, "benchmarks.md"), "." if args.smoke else "benchmarks")
    failed = [n for n, p in parts_run.items() if p["exit_code"] != 0]
    print(f"bench: results in {os.path.relpath(out_dir, ROOT)}/results.json, overview in "
          f"{os.path.relpath(md_dir, ROOT)}/benchmarks.md" + (f"; FAILED parts: {', '.join(failed)}" if failed else ""),
          file=sys.stderr)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
