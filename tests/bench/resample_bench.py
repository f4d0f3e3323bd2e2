#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""fovea resampling benchmark: docs/methods.md 5, reference cases R1 (a: periodic, b: non-periodic), R2 and R5.

Every fovea method runs through the resample-iso CLI (--threads 2); in the same run, on the same input
file and the same output grid, the peers: SimpleITK ResampleImageFilter (linear, cubic B-spline,
Lanczos windowed sinc; 2 threads) and scipy.signal.resample (periodic FFT resampling, on its own grid,
see below). R5 also measures the bare FFTs along z (FFTW through tests/bench/fft_floor.c, and
scipy.fft). Errors are against the analytic functions, evaluated in float64 at the sample positions
that each output's own header gives. Results go to <out>/resample_results.json, charts to <out>/*.png,
and the tables and statements of docs/benchmarks_resample.md are generated from that JSON.

Run it through tests/bench/run --only resample (it builds Release and sets up the Python environment). Internal use:
    resample_bench.py --peer-worker SPEC.json   runs one peer in a fresh process (timing and peak RSS).
"""

import argparse
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import time

import benchlib

THREADS = 2
SLOW_SECONDS = 30.0  # a warm-up slower than this is followed by a single timed run (said in the results)
EDGE_SLICES = 8  # "interior": output samples this far from each end of every resampled axis are left out
SCHEMA = "fovea-resample-bench/1"

# ---------------------------------------------------------------------------------------------------
# Analytic test functions (docs/methods.md 4.7), re-implemented here so that the ground truth does not come
# from the code under test; the phantom tool's own samples on the output grid are compared with it.


class MT19937_64:
    """std::mt19937_64 (the generator libfvr draws the cosine terms from)."""

    N, M = 312, 156
    MASK = (1 << 64) - 1
    UPPER, LOWER = 0xFFFFFFFF80000000, 0x7FFFFFFF

    def __init__(self, seed):
        self.state = [0] * self.N
        self.state[0] = seed & self.MASK
        for i in range(1, self.N):
            prev = self.state[i - 1]
            self.state[i] = (6364136223846793005 * (prev ^ (prev >> 62)) + i) & self.MASK
        self.index = self.N

    def _twist(self):
        s = self.state
        for i in range(self.N):
            x = (s[i] & self.UPPER) | (s[(i + 1) % self.N] & self.LOWER)
            xa = x >> 1
            if x & 1:
                xa ^= 0xB5026F5AA96619E9
            s[i] = s[(i + self.M) % self.N] ^ xa
        self.index = 0

    def __call__(self):
        if self.index >= self.N:
            self._twist()
        x = self.state[self.index]
        self.index += 1
        x ^= (x >> 29) & 0x5555555555555555
        x ^= (x << 17) & 0x71D67FFFEDA60000
        x ^= (x << 37) & 0xFFF7EEE000000000
        x ^= x >> 43
        return x & self.MASK


def _check_mt19937_64():
    rng = MT19937_64(5489)
    for _ in range(9999):
        rng()
    if rng() != 9981545732273789042:  # the C++ standard's required 10000th value
        raise RuntimeError("MT19937_64 re-implementation is wrong")


def cosine_terms(frequency_grid, terms, seed, max_frequency, periodic):
    """The terms of libfvr's make_cosine_sum (phantoms.cpp): frequencies in cycles per phantom unit."""
    rng = MT19937_64(seed)

    def uniform01():
        return float(rng() >> 11) * 2.0**-53

    max_cycles = [0, 0, 0]
    for a in range(3):
        n = frequency_grid[a]
        if n > 1:
            max_cycles[a] = min(int(math.floor(max_frequency * n * (1.0 + 1e-12))), (n - 1) // 2)
    out = []
    while len(out) < terms:
        while True:
            f = [0.0, 0.0, 0.0]
            for a in range(3):
                n = frequency_grid[a]
                if n == 1:
                    continue
                r = uniform01()
                if periodic:
                    span = float(2 * max_cycles[a] + 1)
                    k = min(math.floor(r * span), span - 1.0) - float(max_cycles[a])
                    f[a] = k / 2.0
                else:
                    f[a] = (2.0 * r - 1.0) * max_frequency * n / 2.0
            if not (periodic and f == [0.0, 0.0, 0.0]):
                break
        amplitude = (0.5 + 0.5 * uniform01()) / terms
        phase = 2.0 * math.pi * uniform01()
        out.append((f, amplitude, phase))
    return out


def phantom_units(placement, axis_positions):
    """Per axis, phantom units u = (p - centre) / half extent of the grid the phantom was placed on."""
    import numpy as np

    return [(np.asarray(axis_positions[a], dtype=np.float64) - placement["centre"][a]) / placement["half"][a]
            for a in range(3)]


def truth_cosines(spec, placement, axis_positions):
    """Cosine sum at the separable sample positions; array indexed [z, y, x], float64."""
    import numpy as np

    ux, uy, uz = phantom_units(placement, axis_positions)
    out = np.zeros((len(uz), len(uy), len(ux)), dtype=np.float64)
    for f, amplitude, phase in cosine_terms(spec["frequency_grid"], spec["terms"], spec["seed"],
                                            spec["max_frequency"], spec["periodic"]):
        px = 2.0 * math.pi * f[0] * ux + phase
        py = 2.0 * math.pi * f[1] * uy
        pz = 2.0 * math.pi * f[2] * uz
        out += amplitude * np.cos(pz[:, None, None] + py[None, :, None] + px[None, None, :])
    return out


def truth_marschner_lobb(spec, placement, axis_positions):
    import numpy as np

    ux, uy, uz = phantom_units(placement, axis_positions)
    alpha, fm = spec.get("alpha", 0.25), spec.get("fm", 6.0)
    r = np.hypot(ux[None, :], uy[:, None])  # [y, x]
    radial = np.cos(2.0 * math.pi * fm * np.cos(math.pi * r / 2.0))
    return ((1.0 - np.sin(math.pi * uz / 2.0))[:, None, None] + alpha * (1.0 + radial)[None, :, :]) / (
        2.0 * (1.0 + alpha))


TRUTHS = {"cosines": truth_cosines, "marschner-lobb": truth_marschner_lobb}

# ---------------------------------------------------------------------------------------------------
# Geometry


def read_nrrd(path, data=True):
    """(array [z, y, x] or None, geometry) with geometry = size (x, y, z), spacing, origin, direction (columns)."""
    import numpy as np
    import nrrd

    if data:
        array, header = nrrd.read(path, index_order="C")
    else:
        array, header = None, nrrd.read_header(path)
    vectors = np.asarray(header["space directions"], dtype=np.float64)  # row i = axis i's step vector
    spacing = [float(np.linalg.norm(vectors[i])) for i in range(3)]
    direction = [[float(vectors[c][r] / spacing[c]) for c in range(3)] for r in range(3)]
    geometry = {"size": [int(s) for s in header["sizes"]], "spacing": spacing,
                "origin": [float(v) for v in header["space origin"]], "direction": direction}
    return array, geometry


def is_identity(direction, tol=1e-12):
    return all(abs(direction[r][c] - (1.0 if r == c else 0.0)) <= tol for r in range(3) for c in range(3))


def axis_positions(geometry):
    """Physical positions along each axis (identity direction)."""
    import numpy as np

    if not is_identity(geometry["direction"]):
        raise ValueError("the benchmark's truth needs identity directions")
    return [geometry["origin"][a] + geometry["spacing"][a] * np.arange(geometry["size"][a], dtype=np.float64)
            for a in range(3)]


def placement_of(geometry):
    """Where a phantom written on this grid put the unit cube: centre of the field of view, half extent."""
    return {"centre": [geometry["origin"][a] + 0.5 * (geometry["size"][a] - 1) * geometry["spacing"][a]
                       for a in range(3)],
            "half": [0.5 * geometry["size"][a] * geometry["spacing"][a] for a in range(3)]}


def expected_grid(input_geometry, spacing=None, factor=None):
    """docs/methods.md 1: exactly the requested spacing, size round(n s / s'), centred on the input's centre."""
    size, out_spacing, origin = [], [], []
    centre = placement_of(input_geometry)["centre"]
    for a in range(3):
        n, s = input_geometry["size"][a], input_geometry["spacing"][a]
        if factor is not None:
            sp = s / factor
            m = max(1, int(math.floor(n * factor + 0.5)))
        else:
            sp = spacing
            m = max(1, int(math.floor(n * s / sp + 0.5)))
        size.append(m)
        out_spacing.append(sp)
        origin.append(centre[a] - 0.5 * (m - 1) * sp)
    return {"size": size, "spacing": out_spacing, "origin": origin, "direction": input_geometry["direction"]}


def compare_grids(actual, expected):
    d = {"size_equal": actual["size"] == expected["size"],
         "max_spacing_error_mm": max(abs(actual["spacing"][a] - expected["spacing"][a]) for a in range(3)),
         "max_origin_error_mm": max(abs(actual["origin"][a] - expected["origin"][a]) for a in range(3)),
         "max_direction_error": max(abs(actual["direction"][r][c] - expected["direction"][r][c])
                                    for r in range(3) for c in range(3))}
    d["ok"] = bool(d["size_equal"] and d["max_spacing_error_mm"] < 1e-9 and d["max_origin_error_mm"] < 1e-6
                   and d["max_direction_error"] < 1e-9)
    return d


# ---------------------------------------------------------------------------------------------------
# Peer worker: one peer, one process; times the resampling call only and reports the peak RSS.


def memory_status():
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmHWM", "VmRSS"):
                out[key] = float(value.split()[0]) / 1024.0  # kB -> MiB
    return out


def paired_worker(spec):
    """SimpleITK linear and a fovea command, alternately, so that both see the same machine (drift cancels in
    the ratio of each pair)."""
    import SimpleITK as sitk

    sitk.ProcessObject.SetGlobalDefaultNumberOfThreads(spec["threads"])
    image = sitk.ReadImage(spec["input"])
    reference = sitk.ImageFileReader()
    reference.SetFileName(spec["reference"])
    reference.ReadImageInformation()
    resampler = sitk.ResampleImageFilter()
    resampler.SetOutputOrigin(reference.GetOrigin())
    resampler.SetOutputSpacing(reference.GetSpacing())
    resampler.SetSize([int(v) for v in reference.GetSize()])
    resampler.SetOutputDirection(reference.GetDirection())
    resampler.SetTransform(sitk.Transform())
    resampler.SetInterpolator(sitk.sitkLinear)
    resampler.SetOutputPixelType(sitk.sitkFloat32)
    resampler.SetNumberOfThreads(spec["threads"])
    env = dict(os.environ, FOVEA_WISDOM=spec["wisdom"])
    pairs = []
    for i in range(spec["pairs"] + 1):  # pair 0 is the warm-up
        t0 = time.perf_counter()
        output = resampler.Execute(image)
        t_sitk = time.perf_counter() - t0
        del output
        if os.path.exists(spec["report"]):
            os.remove(spec["report"])
        subprocess.run(["/bin/sh", "-c", '"$@"; exit $?', "sh", *spec["command"]], check=True, capture_output=True,
                       env=env)
        with open(spec["report"]) as f:
            stages = {st["stage"]: st["seconds"] for st in json.load(f)["stages"]}
            t_fovea = stages["resample"] + stages.get("analyse", 0.0)  # auto's analysis is part of its call
        if i > 0:
            pairs.append({"sitk_linear": t_sitk, "fovea": t_fovea, "ratio": t_fovea / t_sitk})
    with open(spec["result"], "w") as f:
        json.dump({"pairs": pairs}, f)
    return 0


def peer_worker(spec_path):
    with open(spec_path) as f:
        spec = json.load(f)
    kind = spec["kind"]
    if kind == "sitk-paired":
        return paired_worker(spec)
    result = {"kind": kind, "memory": {"after_imports": None, "after_load": None, "end": None}}
    t_start = time.perf_counter()

    if kind == "sitk":
        import SimpleITK as sitk

        sitk.ProcessObject.SetGlobalDefaultNumberOfThreads(spec["threads"])
        result["memory"]["after_imports"] = memory_status()
        image = sitk.ReadImage(spec["input"])
        reference = sitk.ImageFileReader()
        reference.SetFileName(spec["reference"])
        reference.ReadImageInformation()
        result["memory"]["after_load"] = memory_status()
        interpolators = {"linear": sitk.sitkLinear, "bspline3": sitk.sitkBSpline3,
                         "lanczos": sitk.sitkLanczosWindowedSinc}
        resampler = sitk.ResampleImageFilter()
        resampler.SetOutputOrigin(reference.GetOrigin())
        resampler.SetOutputSpacing(reference.GetSpacing())
        resampler.SetSize([int(v) for v in reference.GetSize()])
        resampler.SetOutputDirection(reference.GetDirection())
        resampler.SetTransform(sitk.Transform())  # identity
        resampler.SetInterpolator(interpolators[spec["method"]])
        resampler.SetDefaultPixelValue(0.0)
        resampler.SetOutputPixelType(sitk.sitkFloat32)
        resampler.SetNumberOfThreads(spec["threads"])

        def once():
            return resampler.Execute(image)

        def save(output):
            sitk.WriteImage(output, spec["output"])

        result["threads"] = resampler.GetNumberOfThreads()
    elif kind == "scipy-resample":
        import numpy as np
        import nrrd
        from scipy import signal

        result["memory"]["after_imports"] = memory_status()
        array, header = nrrd.read(spec["input"], index_order="C")
        array = np.ascontiguousarray(array, dtype=np.float32)
        result["memory"]["after_load"] = memory_status()
        counts = spec["counts"]  # output count per axis x, y, z (equal to the input's = untouched)

        def once():
            y = array
            for a in range(3):
                if counts[a] != array.shape[2 - a]:
                    y = signal.resample(y, counts[a], axis=2 - a)
            return y

        def save(output):
            vectors = [list(map(float, v)) for v in header["space directions"]]
            for a in range(3):
                scale = array.shape[2 - a] / counts[a]
                vectors[a] = [v * scale for v in vectors[a]]
            out_header = {"space": header.get("space", "left-posterior-superior"), "space directions": vectors,
                          "space origin": [float(v) for v in header["space origin"]], "kinds": ["domain"] * 3}
            nrrd.write(spec["output"], np.ascontiguousarray(output, dtype=np.float32), out_header,
                       index_order="C")

        result["threads"] = 1  # scipy.signal.resample has no worker option: one thread
    elif kind == "scipy-fft-floor":
        import numpy as np
        import nrrd
        from scipy import fft as sfft

        result["memory"]["after_imports"] = memory_status()
        array, _ = nrrd.read(spec["input"], index_order="C")
        array = np.ascontiguousarray(array, dtype=np.float32)  # [z, y, x]
        result["memory"]["after_load"] = memory_status()
        n_out = spec["n_out"]
        if spec["mirror"]:
            array = np.concatenate([array, array[::-1]], axis=0)
            n_out *= 2
        axis = 0
        if spec["layout"] == "contiguous":
            array = np.ascontiguousarray(np.moveaxis(array, 0, -1))  # [y, x, z], beams contiguous (untimed)
            axis = -1
        n = array.shape[axis]
        parts = {"forward": [], "pad": [], "inverse": []}

        def once():
            t0 = time.perf_counter()
            spectrum = sfft.rfft(array, axis=axis, workers=spec["threads"])
            t1 = time.perf_counter()
            shape = list(spectrum.shape)
            shape[axis] = n_out // 2 + 1
            padded = np.zeros(shape, dtype=spectrum.dtype)
            keep = min(n // 2 + 1, n_out // 2 + 1)
            if axis == 0:
                padded[:keep] = spectrum[:keep]
            else:
                padded[..., :keep] = spectrum[..., :keep]
            t2 = time.perf_counter()
            y = sfft.irfft(padded, n=n_out, axis=axis, workers=spec["threads"])
            t3 = time.perf_counter()
            parts["forward"].append(t1 - t0)
            parts["pad"].append(t2 - t1)
            parts["inverse"].append(t3 - t2)
            result["dtype"] = str(y.dtype)
            return y

        def save(output):
            pass

        result["threads"] = spec["threads"]
    else:
        raise ValueError("unknown peer kind " + kind)

    times = []
    warmup = None
    if spec["warmup"]:
        t0 = time.perf_counter()
        output = once()
        warmup = time.perf_counter() - t0
        del output
    runs = spec["runs"]
    if warmup is not None and warmup > spec["slow_seconds"]:
        runs = 1
    output = None
    for _ in range(runs):
        output = None
        t0 = time.perf_counter()
        output = once()
        times.append(time.perf_counter() - t0)
    result["memory"]["end"] = memory_status()
    if kind == "scipy-fft-floor":
        skip = 1 if spec["warmup"] else 0
        result["parts"] = {k: statistics.median(v[skip:]) for k, v in parts.items()}
    result["dtype"] = result.get("dtype") or getattr(output, "dtype", None) and str(output.dtype)
    save(output)
    result.update({"times": times, "warmup": warmup, "runs": runs, "reduced_runs": runs < spec["runs"],
                   "process_seconds": time.perf_counter() - t_start})
    with open(spec["result"], "w") as f:
        json.dump(result, f)
    return 0


# ---------------------------------------------------------------------------------------------------
# Runners


stats, cpu_snapshot, foreign_cpu = benchlib.stats, benchlib.cpu_snapshot, benchlib.foreign_cpu
wait_until_quiet, load_average, machine_info = benchlib.wait_until_quiet, benchlib.load_average, benchlib.machine_info


def shown(command):
    """A command line as the docs show it: tools and scratch files by their base names."""
    return " ".join(os.path.basename(c) if os.path.isabs(c) else c for c in command)


class Bench:
    def __init__(self, args):
        self.args = args
        self.bin = args.bin
        self.work = args.work
        self.runs = args.runs
        self.warmup = not args.smoke
        self.failures = []

    def tool(self, name):
        return os.path.join(self.bin, name)

    # -- fovea -------------------------------------------------------------------------------------
    def fovea_once(self, command, report, env):
        proc, wall, rep = benchlib.run_tool_with_report(command, report, env)
        if proc.returncode != 0 or rep is None or rep.get("status") != "ok":
            return {"ok": False, "returncode": proc.returncode, "stderr": proc.stderr.strip()[-2000:], "wall": wall}
        stages = {s["stage"]: s["seconds"] for s in rep["stages"]}
        # auto's analysis is part of its resampling call
        return {"ok": True, "wall": wall, "stages": stages, "resample": stages.get("resample", 0.0) + stages.get("analyse", 0.0),
                "peak_rss_mib": rep.get("peak_rss_mib"), "report": rep, "stderr": proc.stderr.strip()}

    def run_fovea(self, case_id, variant, input_path, grid_args):
        out = os.path.join(self.work, f"{case_id}-{variant['id']}.nrrd")
        report = os.path.join(self.work, f"{case_id}-{variant['id']}.report.json")
        wisdom = os.path.join(self.work, f"{case_id}-{variant['id']}.wisdom")
        if os.path.exists(wisdom):
            os.remove(wisdom)  # every variant starts without FFTW wisdom; --plan measure makes its own
        env = dict(os.environ, FOVEA_WISDOM=wisdom)
        command = [self.tool("resample-iso"), input_path, "-o", out, *grid_args, *variant["args"],
                   "--threads", str(THREADS), "--report", report]
        entry = {"id": "fovea:" + variant["id"], "label": variant["label"], "kind": "fovea",
                 "command": shown(command),
                 "threads": THREADS}
        warm = None
        if self.warmup:
            warm = self.fovea_once(command, report, env)
            if not warm["ok"]:
                return self.fovea_failed(entry, warm)
            entry["warmup"] = {"resample": warm["resample"], "wall": warm["wall"], "stages": warm["stages"]}
        runs = self.runs if warm is None or warm["resample"] <= SLOW_SECONDS else 1
        results = []
        for _ in range(runs):
            r = self.fovea_once(command, report, env)
            if not r["ok"]:
                return self.fovea_failed(entry, r)
            results.append(r)
        last = results[-1]["report"]
        entry["time"] = stats([r["resample"] for r in results])
        entry["wall"] = stats([r["wall"] for r in results])
        entry["stages"] = {k: statistics.median(r["stages"][k] for r in results) for k in results[-1]["stages"]}
        entry["peak_rss_mib"] = max(r["peak_rss_mib"] for r in results)
        entry["rss_note"] = ("peak RSS of the resample-iso process (its report's peak_rss_mib, getrusage "
                             "ru_maxrss): read, resample and write; started through /bin/sh so that the "
                             "benchmark's own RSS is not inherited")
        entry["reduced_runs"] = runs < self.runs
        entry["axes"] = last.get("results", {}).get("axes")
        entry["warnings"] = last.get("warnings", [])
        entry["report_output_geometry"] = last["outputs"][0]["geometry"]
        entry["report_input_geometry"] = last["inputs"][0]["geometry"]
        entry["output"] = out
        return entry

    def fovea_failed(self, entry, r):
        entry["failed"] = {"returncode": r["returncode"], "stderr": r["stderr"]}
        self.failures.append(f"{entry['id']}: exit {r['returncode']}: {r['stderr']}")
        print(f"bench:   FAILED {entry['label']}: {r['stderr']}", file=sys.stderr)
        return entry

    # -- peers -------------------------------------------------------------------------------------
    def run_worker(self, spec):
        spec_path = spec["result"] + ".spec.json"
        with open(spec_path, "w") as f:
            json.dump(spec, f)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--peer-worker", spec_path],
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            return None, proc.stderr.strip()[-2000:]
        with open(spec["result"]) as f:
            res = json.load(f)
        res["worker_wall"] = wall
        return res, None

    def run_peer(self, case_id, peer, input_path, reference, runs_override=None):
        out = os.path.join(self.work, f"{case_id}-{peer['id']}.nrrd")
        spec = {"kind": peer["kind"], "input": input_path, "reference": reference, "output": out,
                "result": os.path.join(self.work, f"{case_id}-{peer['id']}.result.json"),
                "runs": runs_override or self.runs, "warmup": self.warmup, "threads": THREADS,
                "slow_seconds": SLOW_SECONDS, **peer.get("spec", {})}
        entry = {"id": peer["id"], "label": peer["label"], "kind": "peer", "library": peer["library"],
                 "call": peer["call"]}
        res, err = self.run_worker(spec)
        if res is None:
            entry["failed"] = {"stderr": err}
            self.failures.append(f"{peer['id']}: {err}")
            print(f"bench:   FAILED {peer['label']}: {err}", file=sys.stderr)
            return entry
        entry["time"] = stats(res["times"])
        entry["warmup"] = {"seconds": res["warmup"]} if res["warmup"] is not None else None
        entry["reduced_runs"] = res["reduced_runs"]
        entry["threads"] = res["threads"]
        mem = res["memory"]
        entry["peak_rss_mib"] = mem["end"]["VmHWM"]
        entry["rss_after_load_mib"] = mem["after_load"]["VmHWM"]
        entry["rss_after_imports_mib"] = mem["after_imports"]["VmHWM"]
        entry["rss_note"] = ("peak RSS (VmHWM) of a fresh Python process that imported the library, read the "
                             "input and ran the warm-up and timed calls; the increment over the peak after "
                             "reading the input is rss_increment_mib")
        entry["rss_increment_mib"] = entry["peak_rss_mib"] - entry["rss_after_load_mib"]
        entry["output"] = out
        entry["dtype"] = res.get("dtype")
        if "parts" in res:
            entry["parts"] = res["parts"]
        return entry

    def paired(self, case_id, input_path, reference, grid_args):
        out = os.path.join(self.work, f"{case_id}-paired.nrrd")
        report = os.path.join(self.work, f"{case_id}-paired.report.json")
        wisdom = os.path.join(self.work, f"{case_id}-paired.wisdom")
        if os.path.exists(wisdom):
            os.remove(wisdom)
        command = [self.tool("resample-iso"), input_path, "-o", out, *grid_args, "--threads",
                   str(THREADS), "--report", report]
        spec = {"kind": "sitk-paired", "input": input_path, "reference": reference, "command": command,
                "report": report, "wisdom": wisdom, "threads": THREADS, "pairs": self.runs * 2 + 1,
                "result": os.path.join(self.work, f"{case_id}-paired.result.json")}
        res, err = self.run_worker(spec)
        for path in (out, report):
            if os.path.exists(path):
                os.remove(path)
        if res is None:
            self.failures.append(f"paired check: {err}")
            return {"failed": {"stderr": err}}
        pairs = res["pairs"]
        return {"what": "fovea's default (auto) and SimpleITK linear alternately, same input and grid",
                "pairs": pairs, "ratio": stats([p["ratio"] for p in pairs]),
                "fovea": stats([p["fovea"] for p in pairs]), "sitk_linear": stats([p["sitk_linear"] for p in pairs])}

    # -- FFT floors --------------------------------------------------------------------------------
    def fftw_floor_binary(self):
        exe = os.path.join(self.work, "fft_floor")
        src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fft_floor.c")
        if os.path.exists(exe) and os.path.getmtime(exe) >= os.path.getmtime(src):
            return exe, None
        cc = os.environ.get("CC", "cc")
        try:
            flags = subprocess.run(["pkg-config", "--cflags", "--libs", "fftw3f"], capture_output=True, text=True,
                                   check=True).stdout.split()
        except (OSError, subprocess.CalledProcessError):
            flags = ["-lfftw3f"]
        command = [cc, "-O2", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-o", exe, src, *flags,
                   "-lfftw3f_threads", "-lpthread", "-lm"]
        proc = subprocess.run(command, capture_output=True, text=True)
        if proc.returncode != 0:
            return None, " ".join(command) + ": " + proc.stderr.strip()[-1000:]
        return exe, None

    def fft_floors(self, case_id, input_path, in_geometry, n_out):
        nx, ny, nz = in_geometry["size"]
        floors = {"fftw": [], "scipy": [], "notes": []}
        exe, err = self.fftw_floor_binary()
        if exe is None:
            floors["notes"].append("FFTW floor not built: " + err)
        else:
            # fresh: the inverse writes a newly allocated output each run, as a tool returning a new
            # volume must (its page faults timed); only for the contiguous layout, the faster one.
            variants = [(layout, rigor, mirror, False) for layout in ("strided", "contiguous")
                        for rigor in ("estimate", "measure") for mirror in (False, True)]
            variants += [("contiguous", rigor, mirror, True) for rigor in ("estimate", "measure") for mirror in (False, True)]
            for layout, rigor, mirror, fresh in variants:
                cmd = [exe, str(nx), str(ny), str(nz), str(n_out), str(THREADS), rigor, str(self.runs),
                       layout] + (["mirror"] if mirror else []) + (["fresh"] if fresh else [])
                def once():
                    proc = subprocess.run(cmd, capture_output=True, text=True)
                    if proc.returncode != 0:
                        return {"failed": {"stderr": " ".join(cmd) + ": " + proc.stderr.strip()}}
                    return json.loads(proc.stdout)

                f = measured(self, once)
                if "failed" in f:
                    floors["notes"].append(f["failed"]["stderr"])
                    continue
                floors["fftw"].append(f)
        for layout in ("strided", "contiguous"):
            for mirror in (False, True):
                peer = {"id": f"scipy.fft-floor-{layout}{'-mirror' if mirror else ''}", "label": "scipy.fft floor",
                        "kind": "scipy-fft-floor", "library": "scipy", "call": "scipy.fft.rfft + irfft (workers=2)",
                        "spec": {"n_out": n_out, "mirror": mirror, "layout": layout}}
                e = measured(self, lambda: self.run_peer(case_id, peer, input_path, None))
                e.update({"layout": layout, "mirror": mirror})
                e.pop("output", None)
                floors["scipy"].append(e)
        return floors


# ---------------------------------------------------------------------------------------------------
# Evaluation


def evaluate(path, truth_fn, truth_spec, placement, resampled_axes, edge_curve):
    import numpy as np

    array, geometry = read_nrrd(path)
    truth = truth_fn(truth_spec, placement, axis_positions(geometry))
    diff = array.astype(np.float64) - truth
    rms_truth = float(np.sqrt(np.mean(truth**2)))
    out = {"rel_rms": float(np.sqrt(np.mean(diff**2))) / rms_truth, "max_abs": float(np.max(np.abs(diff))),
           "rms_truth": rms_truth, "output_geometry": geometry}
    interior = diff
    for a in resampled_axes:  # a: 0 = x ... in the [z, y, x] array that is axis 2 - a
        n = interior.shape[2 - a]
        if n > 2 * EDGE_SLICES:
            interior = np.take(interior, range(EDGE_SLICES, n - EDGE_SLICES), axis=2 - a)
    out["interior_rel_rms"] = float(np.sqrt(np.mean(interior**2))) / rms_truth
    if edge_curve:  # along z: RMS over the output slices at each distance from the nearest end
        per_slice = np.mean(diff**2, axis=(1, 2))
        nz = len(per_slice)
        curve = []
        for d in range((nz + 1) // 2):
            ks = sorted({d, nz - 1 - d})
            curve.append(float(np.sqrt(np.mean(per_slice[ks]))) / rms_truth)
        # The error of one slice depends on where it falls between input samples; bins one input spacing
        # wide (here about 3 output slices) average that out for the chart.
        step = geometry["spacing"][2]
        width = max(1, int(round(edge_curve / step)))
        binned = []
        for b0 in range(0, len(curve), width):
            ds = list(range(b0, min(b0 + width, len(curve))))
            ks = sorted({k for d in ds for k in (d, nz - 1 - d)})
            binned.append((float(np.mean(ds)) * step, float(np.sqrt(np.mean(per_slice[ks]))) / rms_truth))
        out["edge_curve"] = {"distance_slices": list(range(len(curve))),
                             "distance_mm": [d * step for d in range(len(curve))], "rel_rms": curve,
                             "bin_mm": width * step, "binned_distance_mm": [b[0] for b in binned],
                             "binned_rel_rms": [b[1] for b in binned]}
    return out, array


# ---------------------------------------------------------------------------------------------------
# Cases


def fovea_variants(case_id):
    spatial = [{"id": "cubic", "label": "cubic (Keys a=-0.5)", "args": ["--method", "cubic"]},
               {"id": "linear", "label": "linear", "args": ["--method", "linear"]},
               {"id": "nearest", "label": "nearest", "args": ["--method", "nearest"]},
               {"id": "lanczos", "label": "lanczos r=3", "args": ["--method", "lanczos"]},
               {"id": "lanczos-r5", "label": "lanczos r=5", "args": ["--method", "lanczos", "--radius", "5"]},
               {"id": "bspline3", "label": "bspline3", "args": ["--method", "bspline3"]}]
    defaults = {"id": "freq", "label": "freq (its window default)", "args": ["--method", "freq"]}
    auto = {"id": "auto", "label": "auto (the default)", "args": []}

    def freq(boundary, window):
        w = "no window" if window == "none" else window
        return {"id": f"freq-{boundary}-{window}", "label": f"freq {boundary}, {w}",
                "args": ["--method", "freq", "--boundary", boundary, "--window", window]}

    if case_id == "R1a":
        return [auto, freq("periodic", "none"), defaults] + spatial
    if case_id == "R1b":
        return [auto, defaults] + [freq(b, "none") for b in ("mirror", "periodic", "bridge", "window")] + spatial
    if case_id == "R2":  # magnification 1.85 < 2: window auto = none, so the defaults are mirror, no window
        return [auto, defaults] + [freq(b, "none") for b in ("periodic", "bridge", "window")] + spatial
    if case_id == "R5":
        return [auto, defaults, {"id": "freq-measure", "label": "freq (window default, --plan measure)",
                                 "args": ["--method", "freq", "--plan", "measure"]}, freq("mirror", "none")] + spatial
    raise KeyError(case_id)


PEERS = [
    {"id": "sitk:linear", "label": "SimpleITK linear", "kind": "sitk", "library": "SimpleITK",
     "call": "ResampleImageFilter, sitkLinear", "spec": {"method": "linear"}},
    {"id": "sitk:bspline3", "label": "SimpleITK B-spline 3", "kind": "sitk", "library": "SimpleITK",
     "call": "ResampleImageFilter, sitkBSpline3 (cubic B-spline, prefiltered)", "spec": {"method": "bspline3"}},
    {"id": "sitk:lanczos", "label": "SimpleITK Lanczos r=5", "kind": "sitk", "library": "SimpleITK",
     "call": "ResampleImageFilter, sitkLanczosWindowedSinc (radius 5, zero-flux Neumann boundary)",
     "spec": {"method": "lanczos"}},
    {"id": "scipy:resample", "label": "scipy.signal.resample", "kind": "scipy-resample", "library": "scipy",
     "call": "scipy.signal.resample along each resampled axis (periodic FFT, own grid, 1 thread)"},
]


def case_definitions(smoke):
    common_cos = {"seed": 1, "terms": 8, "max_frequency": 0.45}
    if smoke:
        r1_size, r1_sp, r2_size, r5_size, r5_sp = [16, 16, 5], [1, 1, 3.2], 20, [32, 32, 8], [0.8, 0.8, 3.0]
    else:
        r1_size, r1_sp, r2_size, r5_size, r5_sp = [128, 128, 40], [1, 1, 3.2], 40, [256, 256, 64], [0.8, 0.8, 3.0]

    def cos_case(size, spacing, periodic, target):
        phantom = ["cosines", "--size", ",".join(map(str, size)), "--spacing", ",".join(map(str, spacing)),
                   "--seed", str(common_cos["seed"]), "--terms", str(common_cos["terms"]),
                   "--max-frequency", str(common_cos["max_frequency"])] + (["--periodic"] if periodic else [])
        truth = dict(kind="cosines", frequency_grid=size, periodic=periodic, **common_cos)
        return {"phantom": phantom, "truth": truth, "grid_args": ["--spacing", str(target)],
                "request": {"spacing": target}}

    cases = {
        "R1a": {"title": "R1a slice interpolation, periodic band-limited data",
                "description": (f"{'x'.join(map(str, r1_size))} at ({', '.join(map(str, r1_sp))}) mm -> 1 mm isotropic; "
                                "a sum of 8 cosines with whole periods over the field of view (exactly periodic "
                                "samples), up to 0.45 cycles per input sample along each axis; error vs the "
                                "analytic function at the output sample centres."),
                **cos_case(r1_size, r1_sp, True, 1)},
        "R1b": {"title": "R1b slice interpolation, non-periodic band-limited data",
                "description": (f"Same grid as R1a; 8 cosines with random real frequencies up to 0.45 cycles per "
                                "input sample per axis (not periodic on the grid); error vs analytic, also over "
                                f"the interior (leaving out {EDGE_SLICES} output slices at each end of z)."),
                "edge_curve": True, **cos_case(r1_size, r1_sp, False, 1)},
        "R2": {"title": "R2 Marschner-Lobb magnified 1.85x",
               "description": (f"Marschner-Lobb (alpha 0.25, f_M 6) sampled at {r2_size}^3 (1 mm), magnified 1.85x per "
                               f"axis to {int(math.floor(r2_size * 1.85 + 0.5))}^3 at 1/1.85 mm; RMS error vs the analytic "
                               "function."),
               "phantom": ["marschner-lobb", "--size", str(r2_size), "--spacing", "1"],
               "truth": {"kind": "marschner-lobb", "alpha": 0.25, "fm": 6.0},
               "grid_args": ["--factor", "1.85"], "request": {"factor": 1.85}},
        "R5": {"title": "R5 scale: 256x256x64 to 0.8 mm isotropic" if not smoke else "R5 scale (smoke size)",
               "description": (f"{'x'.join(map(str, r5_size))} at ({', '.join(map(str, r5_sp))}) mm -> 0.8 mm isotropic "
                               "(z: 64 -> 240 slices); input: 8 non-periodic cosines up to 0.45 cycles per sample "
                               "(so the error is known too); time and peak memory, and the bare FFTs along z."),
               "floors": True, **cos_case(r5_size, r5_sp, False, 0.8)},
    }
    for cid, c in cases.items():
        c["fovea"] = fovea_variants(cid)
        c["peers"] = PEERS
    return cases


def truth_cross_check(bench, case, in_geometry, fovea_geometry, placement):
    """The phantom tool's own samples on fovea's output grid vs the Python truth (validates both)."""
    import numpy as np

    t = case["truth"]
    path = os.path.join(bench.work, f"{case['id']}-truth-phantom.nrrd")
    spacing = ",".join(repr(s) for s in fovea_geometry["spacing"])
    size = ",".join(str(s) for s in fovea_geometry["size"])
    if t["kind"] == "cosines":
        command = [bench.tool("fovea-phantom"), "cosines", "--size", size, "--spacing", spacing,
                   "--frequency-grid", ",".join(map(str, in_geometry["size"])), "--seed", str(t["seed"]),
                   "--terms", str(t["terms"]), "--max-frequency", str(t["max_frequency"])]
        command += ["--periodic"] if t["periodic"] else []
    else:
        command = [bench.tool("fovea-phantom"), "marschner-lobb", "--size", size, "--spacing", spacing]
    proc = subprocess.run(command + ["--threads", str(THREADS), "-o", path], capture_output=True, text=True)
    if proc.returncode != 0:
        return {"command": " ".join(command), "error": proc.stderr.strip()}
    array, geometry = read_nrrd(path)
    truth = TRUTHS[t["kind"]](t, placement, axis_positions(geometry))
    os.remove(path)
    return {"command": shown(command),
            "phantom_grid_vs_fovea_output": compare_grids(geometry, fovea_geometry),
            "max_abs_difference": float(np.max(np.abs(array.astype(np.float64) - truth))),
            "max_abs_truth": float(np.max(np.abs(truth)))}


RETRY_SHARE = 0.10  # a row measured while other processes used more of the CPUs than this is measured again
RETRIES = 2  # at most (1 for rows that take over a minute); the attempt with the least other load is kept


def measured(bench, run):
    """Run one method after waiting (briefly) for a quiet machine; record what else used the CPUs meanwhile,
    and measure again (keeping the quietest attempt) when that was much."""
    attempts = []
    for attempt in range(1 + RETRIES):
        quiet = wait_until_quiet(bench.args.quiet_wait / 5, window_s=1.5) if bench.args.quiet_wait > 0 else None
        before = cpu_snapshot()
        entry = run()
        if not bench.args.smoke:  # /proc/stat counts in 10 ms ticks: judge the load over a second at least
            time.sleep(max(0.0, 1.0 - (time.perf_counter() - before[2])))
        entry["other_cpu"] = foreign_cpu(before, cpu_snapshot())
        if entry["other_cpu"] is not None and quiet is not None:
            entry["other_cpu"]["waited_for_quiet"] = quiet
        attempts.append(entry)
        oc = entry["other_cpu"]
        if bench.args.smoke or "failed" in entry or oc is None or oc["foreign_share"] <= RETRY_SHARE:
            break
        if attempt == RETRIES or (attempt >= 1 and oc["wall_s"] > 60):
            break
        print(f"bench:     other processes used {100 * oc['foreign_share']:.0f}% of the CPUs meanwhile; "
              "measuring again", file=sys.stderr)
    best = min(attempts, key=lambda e: e["other_cpu"]["foreign_share"] if e.get("other_cpu") else 0.0)
    if len(attempts) > 1:
        best["attempts"] = [{"other_share": a["other_cpu"]["foreign_share"],
                             "median_s": a.get("time", {}).get("median") if a.get("time") else None}
                            for a in attempts]
    return best


def run_case(bench, case_id, case):
    print(f"bench: {case_id}: {case['title']}", file=sys.stderr)
    quiet = wait_until_quiet(bench.args.quiet_wait)
    snapshot = cpu_snapshot()
    case = dict(case, id=case_id)
    out = {"title": case["title"], "description": case["description"], "load_average_before": load_average()}
    input_path = os.path.join(bench.work, f"{case_id}-input.nrrd")
    command = [bench.tool("fovea-phantom"), *case["phantom"], "--threads", str(THREADS), "-o", input_path]
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(" ".join(command) + ": " + proc.stderr.strip())
    _, in_geometry = read_nrrd(input_path, data=False)
    placement = placement_of(in_geometry)
    out["input"] = {"command": "fovea-phantom " + " ".join(case["phantom"]), "geometry": in_geometry}
    expected = expected_grid(in_geometry, **case["request"])
    out["expected_output_grid"] = expected
    out["resample_args"] = case["grid_args"]
    resampled_axes = [a for a in range(3) if expected["size"][a] != in_geometry["size"][a]
                      or abs(expected["spacing"][a] - in_geometry["spacing"][a]) > 1e-12]
    truth_spec = dict(case["truth"])
    truth_fn = TRUTHS[truth_spec["kind"]]
    out["truth"] = {"function": truth_spec, "placement": placement,
                    "note": "analytic, float64, at the positions each output's header gives"}

    edge_spacing = in_geometry["spacing"][2] if case.get("edge_curve") else None
    results = []
    reference = None
    for variant in case["fovea"]:
        print(f"bench:   fovea {variant['label']}", file=sys.stderr)
        e = measured(bench, lambda: bench.run_fovea(case_id, variant, input_path, case["grid_args"]))
        if "failed" not in e:
            metrics, _ = evaluate(e["output"], truth_fn, truth_spec, placement, resampled_axes, edge_spacing)
            e["error"] = {k: v for k, v in metrics.items() if k not in ("output_geometry", "edge_curve")}
            if "edge_curve" in metrics:
                e["edge_curve"] = metrics["edge_curve"]
            e["grid"] = compare_grids(metrics["output_geometry"], expected)
            e["grid"]["report_vs_header"] = compare_grids(e["report_output_geometry"], metrics["output_geometry"])
            e["output_geometry"] = metrics["output_geometry"]
            if not e["grid"]["ok"]:
                bench.failures.append(f"{case_id} {e['id']}: output grid differs from docs/methods.md 1: {e['grid']}")
            if variant["id"] == "freq":
                reference = e["output"]
        results.append(e)
    if reference is None:
        reference = next((e["output"] for e in results if "output" in e), None)
    if reference is None:
        raise RuntimeError(f"{case_id}: every fovea run failed")
    _, ref_geometry = read_nrrd(reference, data=False)
    out["truth"]["phantom_cross_check"] = truth_cross_check(bench, case, in_geometry, ref_geometry, placement)

    for peer in case["peers"]:
        print(f"bench:   peer {peer['label']}", file=sys.stderr)
        if peer["kind"] == "scipy-resample":
            counts, note = [], None
            for a in range(3):
                n, s, m = in_geometry["size"][a], in_geometry["spacing"][a], ref_geometry["size"][a]
                if abs(n * s / ref_geometry["spacing"][a] - m) > 1e-6:
                    note = f"axis {a}: {n} x {s} mm / {ref_geometry['spacing'][a]} mm is not an integer count"
                counts.append(m)
            if note:
                results.append({"id": peer["id"], "label": peer["label"], "kind": "peer", "skipped": note})
                continue
            peer = dict(peer, spec={"counts": counts})
        e = measured(bench, lambda: bench.run_peer(case_id, peer, input_path, reference))
        if "failed" not in e:
            metrics, _ = evaluate(e["output"], truth_fn, truth_spec, placement, resampled_axes, edge_spacing)
            e["error"] = {k: v for k, v in metrics.items() if k not in ("output_geometry", "edge_curve")}
            if "edge_curve" in metrics:
                e["edge_curve"] = metrics["edge_curve"]
            e["output_geometry"] = metrics["output_geometry"]
            if peer["kind"] == "sitk":
                e["grid"] = compare_grids(metrics["output_geometry"], ref_geometry)
            else:
                e["grid"] = {"note": "scipy.signal.resample's own grid: first samples coincide with the input's, "
                                     "spacing n*s/N; truth evaluated there",
                             "vs_fovea": compare_grids(metrics["output_geometry"], ref_geometry)}
        results.append(e)
    if case.get("floors"):
        print("bench:   paired: fovea freq and SimpleITK linear alternately", file=sys.stderr)
        out["paired"] = measured(bench, lambda: bench.paired(case_id, input_path, reference, case["grid_args"]))
        print("bench:   FFT floors", file=sys.stderr)
        out["floors"] = bench.fft_floors(case_id, input_path, in_geometry, ref_geometry["size"][2])
    out["results"] = results
    out["load_average_after"] = load_average()
    out["cpu"] = foreign_cpu(snapshot, cpu_snapshot())
    out["cpu"] and out["cpu"].update({"waited_for_quiet": quiet})
    if not bench.args.keep:
        for e in results:
            if e.get("output") and os.path.exists(e["output"]):
                os.remove(e["output"])
        os.remove(input_path)
    for e in results:
        e.pop("output", None)
    return out


# ---------------------------------------------------------------------------------------------------
# Machine and versions


def versions(bench):
    import matplotlib
    import nrrd
    import numpy
    import scipy
    import SimpleITK

    v = {"SimpleITK": SimpleITK.Version.VersionString(), "ITK (in SimpleITK)": SimpleITK.Version.ITKVersionString(),
         "scipy": scipy.__version__, "numpy": numpy.__version__, "matplotlib": matplotlib.__version__,
         "pynrrd": getattr(nrrd, "__version__", "?")}
    for tool in ("resample-iso", "fovea-phantom"):
        proc = subprocess.run([bench.tool(tool), "--version"], capture_output=True, text=True)
        v[tool] = (proc.stdout.strip() or proc.stderr.strip()).replace(f"{tool} (fovea) ", "")
    root = bench.args.root
    try:
        commit = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        # The commit of the source tree at run time: --bin is assumed to be built from it.
        v["source_tree_commit"] = commit + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        pass
    built = [os.path.getmtime(bench.tool(t)) for t in ("resample-iso", "fovea-phantom")]
    v["tools_built"] = datetime.datetime.fromtimestamp(max(built), datetime.timezone.utc).isoformat(timespec="seconds")
    cache = os.path.join(os.path.dirname(os.path.abspath(bench.bin)), "CMakeCache.txt")
    if os.path.exists(cache):
        for line in open(cache):
            if line.startswith("CMAKE_BUILD_TYPE:") or line.startswith("CMAKE_CXX_COMPILER:"):
                key, _, value = line.strip().partition("=")
                v["fovea_" + key.split(":")[0].lower()] = value
    return v


# ---------------------------------------------------------------------------------------------------
# Charts


def pareto(points):
    """Indices of the points no other point beats in both time and error, sorted by time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def chart_case(case_id, case, path, smoke):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [e for e in case["results"] if e.get("time") and e.get("error")]
    if not rows:
        return None
    pts = [(e["time"]["median"], max(e["error"]["rel_rms"], 1e-12)) for e in rows]
    fig, ax = plt.subplots(figsize=(9.5, 6.5))
    for e, (t, err) in zip(rows, pts):
        fovea = e["kind"] == "fovea"
        ax.errorbar([t], [err], xerr=[[t - e["time"]["min"]], [e["time"]["max"] - t]], fmt="o" if fovea else "s",
                    color="tab:blue" if fovea else "tab:orange", ms=7, capsize=3, lw=1)
    front = pareto(pts)
    ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "--", color="grey", lw=1, drawstyle="steps-post",
            label="Pareto front (faster or more accurate than every other point)")
    floors = case.get("floors")
    if floors:
        best = floor_summary(floors)
        if best.get("fftw"):
            ax.axvline(best["fftw"]["total_median"], color="green", ls=":", lw=1.2,
                       label=f"bare FFTW along z ({best['fftw']['layout']}, {best['fftw']['rigor']}): "
                             f"{best['fftw']['total_median']:.3g} s")
    ax.scatter([], [], marker="o", color="tab:blue", label="fovea (resample stage of its report)")
    ax.scatter([], [], marker="s", color="tab:orange", label="peer (the resampling call only)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"median time, s ({THREADS} threads; bars: min-max)")
    ax.set_ylabel("relative RMS error vs analytic")
    ax.set_title(case["title"] + (" [smoke: sizes tiny, times meaningless]" if smoke else ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.margins(x=0.35, y=0.25)
    fig.tight_layout()
    label_points(fig, ax, [(("fovea " if e["kind"] == "fovea" else "") + e["label"], p,
                            "tab:blue" if e["kind"] == "fovea" else "tab:red") for e, p in zip(rows, pts)])
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def label_points(fig, ax, labels, fontsize=8):
    """Labels beside their points, moved up or down (with a leader line) until no two overlap."""
    fig.canvas.draw()
    to_px = ax.transData.transform
    char_w, line_h = fontsize * fig.dpi / 72.0 * 0.56, fontsize * fig.dpi / 72.0 * 1.35
    placed = []

    def free(x0, x1, y0):
        return all(x1 < a0 or x0 > a1 or y0 + line_h <= b0 or y0 >= b0 + line_h for a0, a1, b0 in placed)

    for text, point, color in sorted(labels, key=lambda l: -to_px(l[1])[1]):
        px, py = to_px(point)
        x0, x1 = px + 7, px + 7 + char_w * len(text)
        y = py - 0.4 * line_h
        for step in range(400):
            dy = (step + 1) // 2 * 2.0 * (1 if step % 2 else -1)
            if free(x0, x1, y + dy):
                y += dy
                break
        placed.append((x0, x1, y))
        moved = abs(y - (py - 0.4 * line_h)) > 3
        ax.annotate(text, point, xytext=(x0 - px, y - py), textcoords="offset pixels", fontsize=fontsize,
                    color=color, va="bottom", ha="left",
                    arrowprops={"arrowstyle": "-", "color": color, "lw": 0.5, "alpha": 0.6} if moved else None)


def chart_edges(case_id, case, path, smoke):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [e for e in case["results"] if e.get("edge_curve")]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(9.5, 6))
    styles = {"fovea": "-", "peer": "--"}
    bin_mm = 1.0
    for e in rows:
        c = e["edge_curve"]
        is_freq = e["id"].startswith("fovea:freq")
        if not (is_freq or e["id"] in ("fovea:lanczos-r5", "fovea:bspline3", "sitk:bspline3", "sitk:lanczos",
                                       "scipy:resample")):
            continue
        ax.plot(c["binned_distance_mm"], [max(v, 1e-12) for v in c["binned_rel_rms"]], styles[e["kind"]],
                marker="o" if is_freq else None, ms=3, lw=2 if is_freq else 1,
                label=("fovea " if e["kind"] == "fovea" else "") + e["label"])
        bin_mm = c["bin_mm"]
    ax.set_yscale("log")
    ax.set_xlabel(f"distance of the output slices from the nearer end of z, mm (bins of {bin_mm:g} mm, about one "
                  "input spacing; both ends together)")
    ax.set_ylabel("RMS error over the slices in the bin / RMS of the truth")
    ax.set_title("R1b: error vs distance from the z boundary" + (" [smoke]" if smoke else ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------------
# Markdown (generated from the JSON)


def floor_summary(floors):
    best = {}
    # The floors proper reuse one warm output array; the fresh-output ones are reported beside them.
    ok = [f for f in floors.get("fftw", []) if not f.get("fresh_output")]
    fresh = [f for f in floors.get("fftw", []) if f.get("fresh_output")]
    if ok:
        best["fftw"] = min(ok, key=lambda f: f["total_median"])
        best["fftw_plain"] = min((f for f in ok if not f["mirror"]), key=lambda f: f["total_median"], default=None)
        best["fftw_mirror"] = min((f for f in ok if f["mirror"]), key=lambda f: f["total_median"], default=None)
    if fresh:
        best["fftw_fresh"] = min(fresh, key=lambda f: f["total_median"])
    sc = [f for f in floors.get("scipy", []) if f.get("time")]
    if sc:
        best["scipy"] = min(sc, key=lambda f: f["time"]["median"])
    return best


def fmt_t(t):
    if t is None:
        return "-"
    if t >= 100:
        return f"{t:.0f}"
    if t >= 10:
        return f"{t:.1f}"
    if t >= 1:
        return f"{t:.2f}"
    return f"{t:.3g}"


def fmt_e(e):
    return "-" if e is None else f"{e:.2e}"


def by_id(case, ident):
    return next((e for e in case["results"] if e["id"] == ident and e.get("time")), None)


def case_table(case):
    has_interior = any(e.get("error") and "interior_rel_rms" in e["error"] for e in case["results"])
    lin = by_id(case, "sitk:linear")
    head = ["method", "median s", "min-max s", "runs", "process wall s", "peak RSS MiB", "rel. RMS", "max abs"]
    head += ["interior rel. RMS"] if has_interior else []
    head += ["time / SITK linear", "other load"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in case["results"]:
        if e.get("skipped") or e.get("failed"):
            why = e.get("skipped") or ("FAILED: " + e["failed"].get("stderr", "")[:200])
            lines.append(f"| {('fovea ' if e['kind'] == 'fovea' else '') + e['label']} | {why} |" + " |" * (len(head) - 2))
            continue
        t, err = e["time"], e.get("error", {})
        name = ("fovea " if e["kind"] == "fovea" else "") + e["label"]
        if e["kind"] == "fovea":
            rss = f"{e['peak_rss_mib']:.0f}"
            wall = fmt_t(e["wall"]["median"])
        else:
            rss = f"{e['peak_rss_mib']:.0f} (+{e['rss_increment_mib']:.0f})"
            wall = "-"
        runs = str(t["n"]) + (" (reduced)" if e.get("reduced_runs") else "")
        row = [name, fmt_t(t["median"]), f"{fmt_t(t['min'])}-{fmt_t(t['max'])}", runs, wall, rss,
               fmt_e(err.get("rel_rms")), fmt_e(err.get("max_abs"))]
        row += [fmt_e(err.get("interior_rel_rms"))] if has_interior else []
        row += [f"{t['median'] / lin['time']['median']:.2f}" if lin else "-"]
        oc = e.get("other_cpu")
        row += [f"{100 * oc['foreign_share']:.0f}%" if oc else "-"]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


ACCURACY_TOLERANCE = 0.01  # relative RMS errors within 1% of each other count as equal
FLOAT32_LEVEL = 1e-6  # below this both are at float32 rounding: equal


def less_accurate(a, b):
    return a > b * (1.0 + ACCURACY_TOLERANCE) and not (a < FLOAT32_LEVEL and b < FLOAT32_LEVEL)


def case_summary(case, smoke):
    rows = [e for e in case["results"] if e.get("time") and e.get("error")]
    if not rows:
        return ""
    name = lambda e: ("fovea " if e["kind"] == "fovea" else "") + e["label"]
    best = min(rows, key=lambda e: e["error"]["rel_rms"])
    fast = min(rows, key=lambda e: e["time"]["median"])
    front = [rows[i] for i in pareto([(e["time"]["median"], e["error"]["rel_rms"]) for e in rows])]
    text = f"Most accurate: {name(best)} (rel. RMS {fmt_e(best['error']['rel_rms'])})."
    inner = [e for e in rows if "interior_rel_rms" in e["error"]]
    if inner:
        bi = min(inner, key=lambda e: e["error"]["interior_rel_rms"])
        text += f" Most accurate in the interior: {name(bi)} ({fmt_e(bi['error']['interior_rel_rms'])})."
    if not smoke:
        text += (f" Fastest: {name(fast)} ({fmt_t(fast['time']['median'])} s). On the Pareto front (time, rel. RMS): "
                 + ", ".join(name(e) for e in front) + ".")
    return text


def observations(case, smoke):
    """Data-driven notes: what the numbers of this case say about fovea's defaults and boundaries."""
    out = []
    name = lambda e: ("fovea " if e["kind"] == "fovea" else "") + e["label"]
    d = by_id(case, "fovea:freq")
    plain = by_id(case, "fovea:freq-mirror-none") or by_id(case, "fovea:freq-periodic-none")
    if d and d.get("error") and plain and plain.get("error"):
        windows = {a.get("window") for a in d.get("axes") or []}
        if "welch" in windows:
            out.append(f"- freq (its window default) used the Welch spectral window (`--window auto` picks it above "
                       f"magnification 2); its rel. RMS error is {fmt_e(d['error']['rel_rms'])} against "
                       f"{fmt_e(plain['error']['rel_rms'])} for {plain['label']} (interior "
                       f"{fmt_e(d['error']['interior_rel_rms'])} vs {fmt_e(plain['error']['interior_rel_rms'])}): on "
                       "band-limited content near Nyquist the window, not the boundary, dominates the error.")
    for f_id, p_id in (("fovea:linear", "sitk:linear"), ("fovea:bspline3", "sitk:bspline3"),
                       ("fovea:lanczos-r5", "sitk:lanczos")):
        f, p = by_id(case, f_id), by_id(case, p_id)
        if not (f and p and f.get("error") and p.get("error")):
            continue
        fi, pi = f["error"]["interior_rel_rms"], p["error"]["interior_rel_rms"]
        fo, po = f["error"]["rel_rms"], p["error"]["rel_rms"]
        same_inside = abs(fi - pi) <= 0.05 * max(fi, pi)
        if same_inside and less_accurate(fo, po):
            out.append(f"- {name(f)} and {name(p)} agree in the interior ({fmt_e(fi)} vs {fmt_e(pi)}) but not overall "
                       f"({fmt_e(fo)} vs {fmt_e(po)}): they handle the ends differently, and fovea's ends are worse "
                       "here.")
        elif same_inside and not less_accurate(po, fo):
            out.append(f"- {name(f)} and {name(p)} give the same errors ({fmt_e(fo)} vs {fmt_e(po)}; interior "
                       f"{fmt_e(fi)} vs {fmt_e(pi)}).")
    w = by_id(case, "fovea:freq-window-none")
    if w and w.get("error"):
        truth_max = case["truth"].get("phantom_cross_check", {}).get("max_abs_truth")
        if truth_max and w["error"]["max_abs"] > truth_max:
            out.append(f"- freq with `--boundary window` has a max abs error of {w['error']['max_abs']:.3g}, more "
                       f"than the largest |value| of the truth ({truth_max:.3g}): the reciprocal compensation "
                       "amplifies errors near the ends.")
    if case.get("floors") and not smoke:
        best = floor_summary(case["floors"])
        d = by_id(case, "fovea:freq")
        nearest = by_id(case, "fovea:nearest")
        if d and best.get("fftw_mirror") and nearest:
            fm = best["fftw_mirror"]
            out.append(f"- freq (defaults, mirror: transform lengths {fm['transform_length_in']} -> "
                       f"{fm['transform_length_out']}) took {fmt_t(d['time']['median'])} s, "
                       f"{d['time']['median'] / fm['total_median']:.1f}x the bare FFTW transforms of those lengths "
                       f"on contiguous beams ({fmt_t(fm['total_median'])} s) and "
                       f"{d['time']['median'] / best['fftw']['total_median']:.1f}x the cheapest floor "
                       f"({fmt_t(best['fftw']['total_median'])} s, {best['fftw']['transform_length_in']} -> "
                       f"{best['fftw']['transform_length_out']}); fovea nearest, which does no arithmetic, took "
                       f"{fmt_t(nearest['time']['median'])} s for the same output: about that much of every "
                       "method's time here is not interpolation arithmetic (allocation, first touch of the output, "
                       "passes over memory).")
    return "\n".join(out)


def statements(case, smoke):
    """Plain statements of where each fovea method is slower or less accurate than a peer."""
    peers = [e for e in case["results"] if e["kind"] == "peer" and e.get("time") and e.get("error")]
    out = []
    for e in case["results"]:
        if e["kind"] != "fovea" or not e.get("time") or not e.get("error"):
            continue
        slower, worse, dominated = [], [], []
        for p in peers:
            s = (not smoke) and e["time"]["median"] > p["time"]["median"]
            w = less_accurate(e["error"]["rel_rms"], p["error"]["rel_rms"])
            overlap = e["time"]["min"] <= p["time"]["max"] and p["time"]["min"] <= e["time"]["max"]
            if s:
                slower.append(f"{p['label']} ({fmt_t(e['time']['median'])} s vs {fmt_t(p['time']['median'])} s, "
                              f"{e['time']['median'] / p['time']['median']:.2f}x"
                              + (", ranges overlap" if overlap else "") + ")")
            if w:
                worse.append(f"{p['label']} ({fmt_e(e['error']['rel_rms'])} vs {fmt_e(p['error']['rel_rms'])})")
            if s and w:
                dominated.append(p["label"])
        parts = []
        if dominated:
            parts.append("**slower and less accurate than " + ", ".join(dominated) + "**")
        if slower:
            parts.append("slower than " + "; ".join(slower))
        if worse:
            parts.append("less accurate than " + "; ".join(worse))
        if parts:
            out.append(f"- fovea {e['label']}: " + "; ".join(parts) + ".")
        else:
            out.append(f"- fovea {e['label']}: " + ("more accurate than every peer (speed not judged in smoke mode)."
                                                    if smoke else "faster and more accurate than every peer."))
    return "\n".join(out)


def headline_checks(results):
    """The questions the lead asked, answered from the numbers (R5 speed, kernels vs SITK B-spline)."""
    checks = {}
    r5 = results["cases"].get("R5")
    if r5:
        freq, lin, bsp = by_id(r5, "fovea:freq"), by_id(r5, "sitk:linear"), by_id(r5, "sitk:bspline3")
        freq_m = by_id(r5, "fovea:freq-measure")
        best = floor_summary(r5.get("floors", {}))
        pr = r5.get("paired")
        if pr and pr.get("ratio"):
            checks["R5 default (auto) no slower than SimpleITK linear, paired runs"] = {
                "answer": pr["ratio"]["median"] <= 1.0, "median_ratio": pr["ratio"]["median"],
                "ratio_min": pr["ratio"]["min"], "ratio_max": pr["ratio"]["max"], "pairs": pr["ratio"]["n"],
                "fovea_median_s": pr["fovea"]["median"], "sitk_linear_median_s": pr["sitk_linear"]["median"]}
        for key, f in (("auto", by_id(r5, "fovea:auto")), ("freq", freq), ("freq_measure", freq_m)):
            if f and lin:
                checks[f"R5 {key} no slower than SimpleITK linear"] = {
                    "answer": f["time"]["median"] <= lin["time"]["median"],
                    "fovea_s": f["time"]["median"], "sitk_linear_s": lin["time"]["median"],
                    "ratio": f["time"]["median"] / lin["time"]["median"]}
            if f and best.get("fftw"):
                for name, fl in (("best FFTW floor", best["fftw"]), ("FFTW floor, mirror lengths", best.get("fftw_mirror")),
                                 ("best FFTW floor writing a fresh output volume", best.get("fftw_fresh"))):
                    if fl:
                        checks[f"R5 {key} within 2x of the {name}"] = {
                            "answer": f["time"]["median"] <= 2 * fl["total_median"], "fovea_s": f["time"]["median"],
                            "floor_s": fl["total_median"], "ratio": f["time"]["median"] / fl["total_median"],
                            "floor": f"{fl['layout']}{', fresh output' if fl.get('fresh_output') else ''}, {fl['rigor']}, "
                                     f"lengths {fl['transform_length_in']} -> {fl['transform_length_out']}"}
            if f and best.get("scipy"):
                sc = best["scipy"]
                checks[f"R5 {key} within 2x of the scipy.fft floor"] = {
                    "answer": f["time"]["median"] <= 2 * sc["time"]["median"], "fovea_s": f["time"]["median"],
                    "floor_s": sc["time"]["median"], "ratio": f["time"]["median"] / sc["time"]["median"],
                    "floor": f"{sc['layout']}{', mirror' if sc['mirror'] else ''}"}
    for cid, case in results["cases"].items():
        bsp = by_id(case, "sitk:bspline3")
        for m in ("cubic", "lanczos", "lanczos-r5"):
            f = by_id(case, "fovea:" + m)
            if f and bsp:
                checks[f"{cid} {m} faster than SimpleITK B-spline"] = {
                    "answer": f["time"]["median"] < bsp["time"]["median"], "fovea_s": f["time"]["median"],
                    "sitk_bspline_s": bsp["time"]["median"], "ratio": f["time"]["median"] / bsp["time"]["median"]}
    return checks


def write_markdown(results, path, out_dir):
    smoke = results["mode"] == "smoke"
    rel = os.path.relpath(out_dir, os.path.dirname(os.path.abspath(path)))
    m, v = results["machine"], results["versions"]
    L = []
    L.append("# Resampling benchmarks (docs/methods.md 5: R1, R2, R5)")
    L.append("")
    L.append("<!-- Generated by tests/bench/resample_bench.py from "
             f"{os.path.join(rel, 'resample_results.json')}; do not edit by hand, re-run tests/bench/run. -->")
    L.append("")
    if smoke:
        L.append("**Smoke run: tiny sizes, one run each, no warm-up. The times below mean nothing; this run only "
                 "checks that every method and peer runs and that the grids are right.**")
        L.append("")
    L.append("## How to run")
    L.append("")
    L.append("```sh\ntests/bench/run --only resample   # this part alone (builds Release, makes the Python environment)\n"
             "tests/bench/run                   # every part of the benchmark (docs/benchmarks.md)\n"
             "build/bench-venv/bin/python tests/bench/resample_bench.py --bin DIR --runs N --out DIR --markdown FILE "
             "--work DIR --keep\n```")
    L.append("")
    L.append(f"This run took {results.get('seconds', 0) / 60:.0f} min ({results['mode']} mode). "
             "`tests/bench/run` makes a Python virtual environment in `build/bench-venv` (SimpleITK, scipy, numpy, "
             "matplotlib, pynrrd, itk-rtk from PyPI) and compiles `tests/bench/fft_floor.c` against FFTW. The results are "
             f"in [`{os.path.join(rel, 'resample_results.json')}`]({os.path.join(rel, 'resample_results.json')}); "
             "these tables and statements are generated from it.")
    L.append("")
    L.append("## Machine and versions")
    L.append("")
    L.append(f"- date: {results['date']}")
    L.append(f"- CPU: {m.get('cpu_model')} ({m.get('cpus_available', m.get('logical_cpus'))} logical CPUs available"
             f", SIMD: {', '.join(m.get('simd', []))}), {m.get('memory_gib')} GiB; {m.get('platform')}")
    L.append(f"- load average before the first case: {results['cases'][next(iter(results['cases']))].get('load_average_before')}"
             " (1, 5, 15 min); the machine is shared, so run-to-run spread is shown for every number")
    L.append("- " + ", ".join(f"{k} {val}" for k, val in v.items()))
    s = results["settings"]
    L.append(f"- every method: {s['threads']} threads; median of {s['runs']} timed runs after "
             f"{'one warm-up run' if s['warmup'] else 'no warm-up'} (a method whose warm-up took over "
             f"{s['slow_seconds']:.0f} s gets one timed run, marked 'reduced')")
    L.append("")
    L.append("## What is measured")
    L.append("")
    L.append("- **fovea**: `resample-iso` (the command is in the JSON), one process per run. *Time* is the "
             "`resample` stage of its `--report` (no file IO, FFTW planning included); *process wall* is the whole "
             "process (start-up, read, resample, write). *Peak RSS* is the report's `peak_rss_mib` for the whole "
             "process (getrusage's ru_maxrss, which Linux carries across execve: the tool is started through "
             "`/bin/sh`, which forks it, so it does not inherit the benchmark's own peak; *process wall* includes "
             "that shell, about a millisecond). Every fovea variant starts without FFTW wisdom (`FOVEA_WISDOM` points at a fresh file), so "
             "the default `--plan auto` plans with FFTW_ESTIMATE; `--plan measure` measures in the warm-up and the "
             "timed runs reuse the wisdom it stored.")
    L.append("- **SimpleITK** `ResampleImageFilter` on the same input file, with the output origin, spacing, size "
             "and direction read from fovea's output header (identical grids, checked), identity transform, "
             "float32 output, 2 threads (`SetGlobalDefaultNumberOfThreads(2)` and the filter's own setting). "
             "SimpleITK's `sitkLanczosWindowedSinc` has radius 5 (fovea's `lanczos` defaults to 3, so "
             "`lanczos r=5` is listed too), with a zero-flux Neumann boundary. *Time* is the `Execute` call "
             "only (the B-spline coefficient prefilter runs inside it, as fovea's does inside its stage).")
    L.append("- **scipy.signal.resample** along each resampled axis: FFT resampling that assumes the signal is "
             "periodic over the input's n samples and that the first output sample coincides with the first input "
             "sample. Its output samples lie at x_j = x0 + j n s / N (x0 = the input's first sample), which is not "
             "fovea's centred grid: its error is computed against the analytic function at *its own* positions. "
             "It is single-threaded (no workers option).")
    L.append("- **Peer peak RSS**: VmHWM of a fresh Python process per peer that imported the library, read the "
             "input, ran the warm-up and timed calls; in brackets the increase over the peak after reading the "
             "input (the part the resampling itself needs). fovea's and the peers' RSS include different fixed "
             "costs (a C++ process vs a Python interpreter with its libraries).")
    L.append("- **other load**: the share of the machine's CPU time that other processes (or the hypervisor) "
             "used while that row was measured (from /proc/stat, less this benchmark's own processes). Before each "
             "case the benchmark waits (up to `--quiet-wait` seconds, default 300) and before each row up to a "
             "fifth of that for a moment when that share is under 15%; a row measured while it was over "
             f"{100 * RETRY_SHARE:.0f}% is measured again (up to {RETRIES} times, once for rows over a minute) and "
             "the quietest attempt is kept. Rows with a high share still have inflated times.")
    L.append("- **Errors**: against the analytic function in float64 (docs/methods.md 4.7, re-implemented in the "
             "script, including libfvr's random draw of the cosine terms), evaluated at the sample positions that "
             "each output's own header gives: relative RMS = RMS(error) / RMS(truth), and the max abs error. "
             "The phantom tool's own samples on the output grid (`fovea-phantom ... --frequency-grid`) are compared "
             "with that truth in every case (see the JSON, `truth.phantom_cross_check`).")
    L.append("")
    checks = results.get("checks", {})
    if checks and not smoke:
        L.append("## Headline checks")
        L.append("")
        L.append("| question | answer | numbers |")
        L.append("|---|---|---|")
        for q, c in checks.items():
            nums = ", ".join(f"{k} {fmt_t(val) if isinstance(val, float) else val}" for k, val in c.items()
                             if k != "answer")
            L.append(f"| {q} | {'yes' if c['answer'] else '**no**'} | {nums} |")
        L.append("")
    for cid, case in results["cases"].items():
        L.append(f"## {case['title']}")
        L.append("")
        L.append(case["description"] + (f" (measured {case['date']})" if results.get("merged_from") else ""))
        L.append("")
        L.append(f"Input: `fovea-phantom {' '.join(case['input']['command'].split()[1:])}`; "
                 f"`resample-iso IN -o OUT {' '.join(case['resample_args'])} --threads {THREADS}`; output grid "
                 f"{'x'.join(map(str, case['expected_output_grid']['size']))} at "
                 f"{', '.join(f'{s:.6g}' for s in case['expected_output_grid']['spacing'])} mm, origin "
                 f"({', '.join(f'{o:.6g}' for o in case['expected_output_grid']['origin'])}).")
        L.append("")
        L.append(case_table(case))
        L.append("")
        bad = [e for e in case["results"] if e.get("grid") and e["grid"].get("ok") is False]
        for e in bad:
            L.append(f"**Grid mismatch** for {e['label']}: {json.dumps(e['grid'])}")
        cc = case["truth"].get("phantom_cross_check", {})
        if cc:
            L.append(f"Truth cross-check: `fovea-phantom` on the output grid differs from the script's analytic truth by "
                     f"at most {cc.get('max_abs_difference', float('nan')):.2e} (|truth| up to "
                     f"{cc.get('max_abs_truth', float('nan')):.3g}; float32 rounding); its grid "
                     f"{'matches' if cc.get('phantom_grid_vs_fovea_output', {}).get('ok') else '**does not match**'} "
                     "fovea's output header.")
            L.append("")
        for chart in case.get("charts", []):
            L.append(f"![{cid}]({os.path.join(rel, os.path.basename(chart))})")
            L.append("")
        if case.get("floors"):
            L.append(floors_markdown(case))
            L.append("")
        pr = case.get("paired")
        if pr and pr.get("ratio"):
            oc = pr.get("other_cpu")
            L.append(f"Paired runs ({pr['ratio']['n']} pairs after a warm-up pair): fovea's default (auto: analysis, "
                     "then its filter or, where the model check fails, sinc) and "
                     "SimpleITK linear one after the other in each pair, so that both see the same machine. "
                     f"fovea time / SimpleITK time: median {pr['ratio']['median']:.2f} (range "
                     f"{pr['ratio']['min']:.2f}-{pr['ratio']['max']:.2f}); fovea median "
                     f"{fmt_t(pr['fovea']['median'])} s, SimpleITK linear median {fmt_t(pr['sitk_linear']['median'])} s"
                     + (f"; other load {100 * oc['foreign_share']:.0f}%" if oc else "") + ".")
            L.append("")
        fo = by_id(case, "fovea:auto") or by_id(case, "fovea:freq")
        if fo and fo.get("stages"):
            L.append(f"fovea {fo['label']} report stages, median s: " +
                     ", ".join(f"{k} {fmt_t(val)}" for k, val in fo["stages"].items()) +
                     f"; axes: {json.dumps(fo.get('axes'))}.")
            L.append("")
        L.append(case_summary(case, smoke))
        L.append("")
        obs = observations(case, smoke)
        if obs:
            L.append("What the numbers say about fovea here:")
            L.append("")
            L.append(obs)
            L.append("")
        if case.get("cpu"):
            c = case["cpu"]
            L.append(f"While this case ran ({fmt_t(c['wall_s'])} s), other processes on the machine (or the hypervisor) used "
                     f"{fmt_t(c['foreign_cpu_s'])} CPU-seconds ({100 * c['foreign_share']:.0f}% of the "
                     f"{c['cpus']} CPUs' time); load average before/after: {case.get('load_average_before')} / "
                     f"{case.get('load_average_after')}"
                     + (f"; the case started after waiting {fmt_t(c['waited_for_quiet']['waited_s'])} s for a quiet "
                        "machine" + ("" if c['waited_for_quiet']['quiet'] else " (it did not become quiet)")
                        if c.get("waited_for_quiet") else "") + ".")
            L.append("")
        L.append("Where fovea is slower or less accurate than a peer here (relative RMS errors within "
                 f"{100 * ACCURACY_TOLERANCE:.0f}% of each other, or both below {FLOAT32_LEVEL:g}, count as equal; "
                 "scipy.signal.resample's error is measured on its own grid):")
        L.append("")
        L.append(statements(case, smoke))
        L.append("")
        warn = {w for e in case["results"] if e["kind"] == "fovea" for w in e.get("warnings", [])}
        if warn:
            L.append("Warnings fovea printed: " + "; ".join(sorted(warn)))
            L.append("")
    with open(path, "w") as f:
        f.write("\n".join(L).rstrip() + "\n")


def floors_markdown(case):
    floors = case["floors"]
    L = ["Bare FFTs along z on the same array (float32, 2 threads, the forward transform, the copy into the "
         "zero-padded spectrum and the inverse; no window, no boundary handling, no normalisation). *strided*: the "
         "volume as stored (x fastest, so z has stride nx*ny); *contiguous*: every beam contiguous (as after a "
         "transpose, which is not timed). *mirror*: lengths doubled, as a mirror-extended transform needs. "
         "*fresh output*: each run's inverse writes a newly allocated output (its first touch of every page timed, "
         "as for a tool returning a new volume); the others reuse one warm output array.", "",
         "| floor | layout | lengths | planning | median s | min s | forward / pad / inverse s | other load |",
         "|---|---|---|---|---|---|---|---|"]

    def load(f):
        return f"{100 * f['other_cpu']['foreign_share']:.0f}%" if f.get("other_cpu") else "-"

    for f in floors.get("fftw", []):
        L.append(f"| FFTW {f['fftw_version']} | {f['layout']}{', fresh output' if f.get('fresh_output') else ''} | {f['transform_length_in']} -> {f['transform_length_out']} | "
                 f"{f['rigor']} ({fmt_t(f['plan_seconds'])} s) | {fmt_t(f['total_median'])} | {fmt_t(f['total_min'])} | "
                 f"{fmt_t(f['forward_median'])} / {fmt_t(f['pad_median'])} / {fmt_t(f['inverse_median'])} | {load(f)} |")
    for f in floors.get("scipy", []):
        if not f.get("time"):
            continue
        n = case["input"]["geometry"]["size"][2]
        nout = case["expected_output_grid"]["size"][2]
        k = 2 if f["mirror"] else 1
        p = f.get("parts", {})
        L.append(f"| scipy.fft (pocketfft) | {f['layout']} | {k * n} -> {k * nout} | - | {fmt_t(f['time']['median'])} | "
                 f"{fmt_t(f['time']['min'])} | {fmt_t(p.get('forward'))} / {fmt_t(p.get('pad'))} / {fmt_t(p.get('inverse'))} | "
                 f"{load(f)} |")
    for note in floors.get("notes", []):
        L.append("")
        L.append("Note: " + note)
    return "\n".join(L)


# ---------------------------------------------------------------------------------------------------


def publish(results, out_dir, markdown):
    """Charts, the JSON and the markdown, all from the results."""
    smoke = results["mode"] == "smoke"
    for cid, case in results["cases"].items():
        charts = [chart_case(cid, case, os.path.join(out_dir, f"resample_{cid}.png"), smoke)]
        if any(e.get("edge_curve") for e in case["results"]):
            charts.append(chart_edges(cid, case, os.path.join(out_dir, f"resample_{cid}_edges.png"), smoke))
        case["charts"] = [os.path.basename(c) for c in charts if c]
    with open(os.path.join(out_dir, "resample_results.json"), "w") as f:
        json.dump(results, f, indent=1)
    write_markdown(results, markdown, out_dir)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    parser.add_argument("--bin", help="folder with resample-iso and phantom [default: ROOT/build/release/bin]")
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, one run, no warm-up, no speed judgement")
    parser.add_argument("--runs", type=int, help="timed runs per method (median reported) [default: 5; smoke: 1]")
    parser.add_argument("--out", help="results folder [default: ROOT/docs/benchmarks; smoke: ROOT/build/bench-smoke]")
    parser.add_argument("--markdown", help="tables file [default: ROOT/docs/benchmarks_resample.md; smoke: OUT/benchmarks_resample.md]")
    parser.add_argument("--work", help="scratch folder for volumes [default: ROOT/build/bench-work]")
    parser.add_argument("--cases", default="R1a,R1b,R2,R5", help="comma-separated subset of R1a,R1b,R2,R5")
    parser.add_argument("--keep", action="store_true", help="keep the volumes in the work folder")
    parser.add_argument("--quiet-wait", type=float, help="before each case wait up to this many seconds for other "
                        "processes to use under 15%% of the CPUs, and up to a fifth of it before each method "
                        "[default: 300; smoke: 0]")
    parser.add_argument("--merge", action="store_true", help="keep the other cases of OUT's existing JSON "
                        "(with --cases: re-measure only those)")
    parser.add_argument("--from-json", metavar="JSON", help="only redraw the charts and rewrite the markdown from a results JSON")
    parser.add_argument("--peer-worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.peer_worker:
        return peer_worker(args.peer_worker)

    root = os.path.abspath(args.root)
    args.bin = os.path.abspath(args.bin or os.path.join(root, "build", "release", "bin"))
    args.runs = args.runs or (1 if args.smoke else 5)
    if args.quiet_wait is None:
        args.quiet_wait = 0.0 if args.smoke else 300.0
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    args.out = os.path.abspath(args.out or (os.path.join(root, "build", "bench-smoke") if args.smoke
                                           else os.path.join(root, "docs", "benchmarks")))
    args.markdown = os.path.abspath(args.markdown or (os.path.join(args.out, "benchmarks_resample.md") if args.smoke
                                                      else os.path.join(root, "docs", "benchmarks_resample.md")))
    args.work = os.path.abspath(args.work or os.path.join(root, "build", "bench-smoke-work" if args.smoke
                                                          else "bench-work"))
    if args.from_json:
        with open(args.from_json) as f:
            results = json.load(f)
        os.makedirs(args.out, exist_ok=True)
        publish(results, args.out, args.markdown)
        print(f"bench: redrew the charts in {args.out} and wrote {args.markdown}", file=sys.stderr)
        return 0
    for tool in ("resample-iso", "fovea-phantom"):
        if not os.access(os.path.join(args.bin, tool), os.X_OK):
            print(f"bench: {os.path.join(args.bin, tool)} not found; build fovea first (./dev build release) "
                  "or pass --bin DIR", file=sys.stderr)
            return 2
    os.makedirs(args.out, exist_ok=True)
    os.makedirs(args.work, exist_ok=True)
    _check_mt19937_64()

    bench = Bench(args)
    wanted = [c.strip() for c in args.cases.split(",") if c.strip()]
    definitions = case_definitions(args.smoke)
    unknown = [c for c in wanted if c not in definitions]
    if unknown:
        parser.error("unknown case(s) " + ", ".join(unknown))
    results = {"schema": SCHEMA, "mode": "smoke" if args.smoke else "full",
               "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               "machine": machine_info(), "versions": versions(bench),
               "settings": {"threads": THREADS, "runs": args.runs, "warmup": bench.warmup,
                            "slow_seconds": SLOW_SECONDS, "interior_edge_slices": EDGE_SLICES},
               "cases": {}}
    previous = None
    if args.merge and os.path.exists(os.path.join(args.out, "resample_results.json")):
        with open(os.path.join(args.out, "resample_results.json")) as f:
            previous = json.load(f)
        if previous.get("mode") != results["mode"]:
            previous = None
    t0 = time.perf_counter()
    for cid in wanted:
        results["cases"][cid] = run_case(bench, cid, definitions[cid])
        results["cases"][cid]["date"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    if previous:
        merged = {}
        for cid in definitions:
            if cid in results["cases"]:
                merged[cid] = results["cases"][cid]
            elif cid in previous["cases"]:
                merged[cid] = previous["cases"][cid]
                merged[cid].setdefault("date", previous.get("date"))
        results["cases"] = merged
        results["merged_from"] = {"date": previous.get("date"), "kept": [c for c in merged if c not in wanted]}
    floors_fftw = [f for c in results["cases"].values() for f in c.get("floors", {}).get("fftw", [])]
    if floors_fftw:
        results["versions"]["FFTW (floor program)"] = floors_fftw[0]["fftw_version"]
    results["checks"] = headline_checks(results)
    results["seconds"] = time.perf_counter() - t0 + (previous.get("seconds", 0) if previous else 0)
    results["failures"] = bench.failures

    publish(results, args.out, args.markdown)
    print(f"bench: wrote {os.path.join(args.out, 'resample_results.json')}, charts and {args.markdown} "
          f"({results['seconds']:.0f} s)", file=sys.stderr)
    if bench.failures:
        print("bench: failures:\n  " + "\n  ".join(bench.failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
