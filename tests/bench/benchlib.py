# SPDX-License-Identifier: GPL-3.0-or-later
"""What every fovea benchmark script shares: the machine and versions it records, the statistics of a
timing series, the peak memory of a child process, and waiting for a quiet machine (ours is shared).

The scripts import it as `import benchlib` (they run as tests/bench/NAME.py, so this folder is on sys.path).
"""

import datetime
import importlib.metadata
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def now_iso():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def machine_info():
    info = {"platform": platform.platform(), "python": platform.python_version(), "logical_cpus": os.cpu_count()}
    try:
        info["cpus_available"] = len(os.sched_getaffinity(0))
    except AttributeError:
        pass
    try:
        with open("/proc/cpuinfo") as f:
            lines = f.read().splitlines()
        models = [l.split(":", 1)[1].strip() for l in lines if l.startswith("model name")]
        info["cpu_model"] = models[0] if models else None
        for key in ("cpu cores", "siblings", "cpu MHz", "cache size"):
            vals = [l.split(":", 1)[1].strip() for l in lines if l.startswith(key)]
            if vals:
                info[key.replace(" ", "_")] = vals[0]
        flags = next((l.split(":", 1)[1].split() for l in lines if l.startswith("flags")), [])
        info["simd"] = [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in flags]
    except OSError:
        pass
    try:
        with open("/proc/meminfo") as f:
            info["memory_gib"] = round(int(f.readline().split()[1]) / 1024 / 1024, 1)
    except OSError:
        pass
    return info


def debian_version(package):
    try:
        proc = subprocess.run(["dpkg-query", "-W", "-f", "${Version}", package], capture_output=True, text=True)
        return proc.stdout.strip() if proc.returncode == 0 else None
    except OSError:
        return None


def python_versions(distributions=("SimpleITK", "scipy", "numpy", "matplotlib", "pynrrd", "itk-rtk")):
    """Versions of the named PyPI distributions installed in this interpreter (the peers and the chart tools)."""
    out = {}
    for name in distributions:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def fovea_versions(bin_dir, tools, root=ROOT):
    """The tools' --version, the source commit (and whether it was dirty), the build type of bin_dir."""
    v = {}
    for tool in tools:
        proc = subprocess.run([os.path.join(bin_dir, tool), "--version"], capture_output=True, text=True)
        v[tool] = ((proc.stdout.strip() or proc.stderr.strip()).splitlines() or ["?"])[0]
    try:
        commit = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no", "--", "libfvr",
                                "libresample", "tools", "pipelines"], capture_output=True, text=True).stdout.strip()
        v["fovea commit"] = commit + (" (with uncommitted changes in the C++ sources)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        pass
    cache = os.path.join(os.path.dirname(os.path.abspath(bin_dir)), "CMakeCache.txt")
    if os.path.exists(cache):
        for line in open(cache):
            if line.startswith("CMAKE_BUILD_TYPE:"):
                v["build type"] = line.strip().partition("=")[2]
    for package, label in (("libfftw3-single3", "FFTW (libfftw3-single3)"), ("libinsighttoolkit5-dev", "ITK (Debian)"),
                           ("libopenimageio-dev", "OpenImageIO (Debian)")):
        version = debian_version(package)
        if version:
            v[label] = version
    return v


def stats(values):
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values),
            "values": values}


def run_measured(command, cwd=None, env=None):
    """Run a command to completion: (CompletedProcess, wall seconds, peak RSS in MiB of exactly that child)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(command, stdout=out, stderr=err, cwd=cwd, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen must not wait again
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(command, proc.returncode, out.read(), err.read()), wall, usage.ru_maxrss / 1024.0


def run_tool_with_report(command, report, env=None):
    """One fovea tool run that writes its --report to `report`: (CompletedProcess, wall seconds, the report
    as JSON or None). Through sh, which forks the tool: on Linux getrusage's ru_maxrss (the report's
    peak_rss_mib) survives execve, so a tool started straight from this (large) Python process would report
    this process's peak RSS instead of its own; a child forked by a small shell starts afresh."""
    if os.path.exists(report):
        os.remove(report)
    t0 = time.perf_counter()
    proc = subprocess.run(["/bin/sh", "-c", '"$@"; exit $?', "sh", *command], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    rep = None
    if os.path.exists(report):
        with open(report) as f:
            rep = json.load(f)
    return proc, wall, rep


def children_peak_rss_mib():
    """The largest peak RSS of any waited-for child so far (Linux: ru_maxrss of RUSAGE_CHILDREN, in KiB)."""
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def grid_points(geometry, k):
    """Physical points (N x 3) of slice k of a grid given as fovea's report geometry (size, spacing, origin,
    direction), x fastest."""
    import numpy as np

    nx, ny, _ = geometry["size"]
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    idx = np.stack([i.ravel(), j.ravel(), np.full(i.size, k)], axis=1).astype(np.float64)
    d = np.array(geometry["direction"]) * np.array(geometry["spacing"])[None, :]
    return idx @ d.T + np.array(geometry["origin"])


def cpu_snapshot():
    """(busy CPU-seconds of the whole machine, CPU-seconds of this process and its finished children, wall)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
        busy = (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")  # all but idle and iowait
    except (OSError, ValueError, IndexError):
        busy = None
    t = os.times()
    return busy, t.user + t.system + t.children_user + t.children_system, time.perf_counter()


def foreign_cpu(before, after):
    """How much of the machine other processes used between two snapshots."""
    if before[0] is None or after[0] is None:
        return None
    wall = after[2] - before[2]
    foreign = max(0.0, (after[0] - before[0]) - (after[1] - before[1]))
    cpus = os.cpu_count() or 1
    return {"wall_s": wall, "foreign_cpu_s": foreign, "cpus": cpus,
            "foreign_share": min(1.0, foreign / (wall * cpus)) if wall > 0 else 0.0}


def wait_until_quiet(limit_s, window_s=5.0, share=0.15):
    """Wait (at most limit_s) for a window in which other processes use under `share` of the CPUs."""
    if limit_s <= 0:
        return None
    t0 = time.perf_counter()
    while True:
        a = cpu_snapshot()
        time.sleep(window_s)
        f = foreign_cpu(a, cpu_snapshot())
        waited = time.perf_counter() - t0
        if f is None or f["foreign_share"] < share:
            return {"quiet": True, "waited_s": waited, "foreign_share": f and f["foreign_share"]}
        if waited >= limit_s:
            print(f"bench:   the machine is still busy ({100 * f['foreign_share']:.0f}% of the CPUs used by other "
                  f"processes); going on", file=sys.stderr)
            return {"quiet": False, "waited_s": waited, "foreign_share": f["foreign_share"]}


def load_average():
    try:
        return [float(v) for v in open("/proc/loadavg").read().split()[:3]]
    except OSError:
        return None


def part_arguments(doc, name, markdown_name, default_runs):
    """The command line every benchmark part shares: --bin, --smoke, --runs, --out, --markdown, --work.
    Returns (args, out_dir, markdown_path): smoke runs write into build/bench-smoke, full runs into docs/."""
    import argparse
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bin", default=os.path.join(ROOT, "build", "release", "bin"))
    parser.add_argument("--smoke", action="store_true")
    parser.add_argument("--runs", type=int)
    parser.add_argument("--out")
    parser.add_argument("--markdown")
    parser.add_argument("--work", default=os.path.join(ROOT, "build", "bench-work", name))
    args = parser.parse_args()
    args.runs = args.runs or (1 if args.smoke else default_runs)
    out_dir = args.out or (os.path.join(ROOT, "build", "bench-smoke") if args.smoke else os.path.join(ROOT, "docs", "benchmarks"))
    md = args.markdown or (os.path.join(out_dir, markdown_name) if args.smoke else os.path.join(ROOT, "docs", markdown_name))
    os.makedirs(out_dir, exist_ok=True)
    return args, out_dir, md
