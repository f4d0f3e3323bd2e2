#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""fovea stability map (issue 9): where each method fails, and how badly, measured with fovea's own CLI tools.

Every input is generated here from an analytic function (numpy -> NRRD through pynrrd), every tool runs with
--threads 1 and --report, and every error is against the analytic truth evaluated here in float64 at the sample
positions the output's own header gives (the truth never comes from the code under test). Accuracy only: nothing
is timed. Failure modes (issue 9):

  gibbs       ringing overshoot at a step edge: resample-iso --method freq with each --window, and the spatial
              kernels, at several magnifications
  wraparound  --boundary periodic (and mirror, bridge, window) on smooth non-periodic beams with a growing
              end-to-end jump, the jump measured as libresample's end_to_end_jump measures it
  fvr         fvr-project on the head phantom: error vs exact projection, dishing, aliasing vs --pad and --interp
  chirpz      resample-iso --fft chirpz against --fft fftw and against the analytic band-limited truth vs length
  rotation    rotate-scaled about z near 180 degrees (and about an oblique axis), single and round trip
  extremes    extreme ratios (x0.1 .. x20), axes of 1-16 samples, int16 clamping
  gradient    gradient-shade's estimators on band-limited cosines from smooth to near Nyquist, at the voxels and
              between them: where the truncated ideal derivative loses to central differences

Results: <out>/stability.json (schema fovea-stability/1: measurements with the exact parameters of every command,
and "zones" whose thresholds are derived from the measurements by the rules in derive_zones()), charts
<out>/stability_*.png, and the markdown (default docs/stability.md) generated from the JSON.

    build/bench-venv/bin/python tests/bench/stability_bench.py [--bin DIR] [--out DIR] [--markdown FILE]
                                                               [--work DIR] [--smoke]

--smoke: tiny sizes and few points (< 60 s); it writes only under build/bench-smoke (never docs/).
"""

import argparse
import datetime
import json
import math
import os
import re
import subprocess
import sys
import time

import numpy as np

import benchlib

SCHEMA = "fovea-stability/1"
THREADS = 1
SEED = 20261214
EDGE_SAMPLES = 8  # "edge region": output samples within this many input samples of either end of the beam

# Criteria of the zones (derive_zones); every threshold is computed from the measurements with these.
WRAP_ABSOLUTE = 0.1  # periodic's edge-region RMS error over the base signal's RMS (a failure in its own right)
WRAP_RATIO = 2.0  # alternative rule: periodic's edge-region RMS error over mirror's (periodic is worse than mirror
                  # by that on almost any non-periodic data, so this rule would warn on nearly every image)
FVR_DEFAULT_RATIO = 2.0  # an interpolation's error over the error of fvr-project's defaults on the same volume
FVR_DEFAULT = ("bspline3", 0.5)  # fvr-project's defaults (its --help; --premultiply auto)
FVR_PAD_RATIO = 1.5  # alternative rule: an interpolation's error over its own error at the largest measured pad (1.0)
CHIRPZ_LIMIT = 1e-5  # relative RMS error (float32 data carry ~6e-8; 1e-5 = clearly worse than float rounding)
ROTATE_RATIO = 2.0  # error near 180 degrees over the worst error away from it
SHORT_AXIS_OVERSHOOT = 0.05  # freq's excursion beyond the input's value range, as a share of that range
EXTREME_RATIO = 10.0  # spatial kernel's error over freq's at the same minification
EXTREME_FLOOR = 0.01  # ... and at least 1 % relative RMS


def log(msg):
    print("stability: " + msg, file=sys.stderr, flush=True)


def round_sig(x, digits=2):
    """x rounded to `digits` significant digits (None stays None)."""
    if x is None or x == 0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits - 1}e}")


def round_pad(x, step=0.05):
    """A --pad threshold to the nearest multiple of `step`, at least `step` (a pad is set in such steps)."""
    if x is None:
        return None
    return max(step, round(round(x / step) * step, 10))


def rms(a):
    a = np.asarray(a, dtype=np.float64)
    return float(np.sqrt(np.mean(a * a))) if a.size else float("nan")


# ---------------------------------------------------------------------------------------------------
# Files


def write_volume(path, array_zyx, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0)):
    """float32 NRRD, identity direction; array indexed [z, y, x]."""
    import nrrd

    a = np.ascontiguousarray(np.asarray(array_zyx, dtype=np.float32))
    if a.ndim != 3:
        raise ValueError("write_volume needs an array [z, y, x]")
    header = {"space": "left-posterior-superior", "space directions": np.diag(spacing).tolist(),
              "space origin": [float(o) for o in origin], "kinds": ["domain"] * 3}
    nrrd.write(path, a, header, index_order="C")


def read_volume(path):
    """(array [z, y, x] float64, geometry {size (x,y,z), spacing, origin, direction columns}, axis positions)."""
    import nrrd

    array, header = nrrd.read(path, index_order="C")
    array = np.asarray(array, dtype=np.float64)
    if array.ndim == 2:
        array = array[None]
    vectors = np.asarray(header["space directions"], dtype=np.float64)  # row i = step vector of axis i
    sizes = [int(s) for s in header["sizes"]] + [1] * (3 - len(header["sizes"]))
    spacing = [float(np.linalg.norm(vectors[i])) for i in range(len(vectors))] + [1.0] * (3 - len(vectors))
    origin = [float(v) for v in header["space origin"]] + [0.0] * (3 - len(header["space origin"]))
    direction = [[float(vectors[c][r] / spacing[c]) if c < len(vectors) and r < len(vectors) else float(r == c)
                  for c in range(3)] for r in range(3)]
    geometry = {"size": sizes, "spacing": spacing, "origin": origin, "direction": direction}
    positions = [origin[a] + spacing[a] * np.arange(sizes[a], dtype=np.float64) for a in range(3)]
    if array.shape != (sizes[2], sizes[1], sizes[0]):
        array = array.reshape(sizes[2], sizes[1], sizes[0])
    return array, geometry, positions


grid_points = benchlib.grid_points


# ---------------------------------------------------------------------------------------------------
# Tool runs


class Runner:
    def __init__(self, args):
        self.bin = args.bin
        self.work = args.work
        self.env = dict(os.environ)
        # A private FFTW wisdom file: nothing from other runs or tools changes what is measured.
        self.env["FOVEA_WISDOM"] = os.path.join(self.work, "fftwf.wisdom")
        self.runs = 0
        self.failures = []  # runs expected to succeed that did not

    def path(self, name):
        return os.path.join(self.work, name)

    def tool(self, name):
        return os.path.join(self.bin, name)

    def run(self, tool, args, expect_ok=True):
        """One tool run with --threads 1 and a JSON report. Returns rc, the stderr, the report (or None) and the
        command as recorded (tool name, work-folder file names)."""
        report = self.path("report.json")
        if os.path.exists(report):
            os.remove(report)
        full = [self.tool(tool)] + [str(a) for a in args] + ["--threads", str(THREADS), "--report", report]
        proc = subprocess.run(full, capture_output=True, text=True, env=self.env)
        self.runs += 1
        rep = None
        if os.path.exists(report):
            with open(report) as f:
                rep = json.load(f)
        shown = [tool] + [os.path.basename(a) if isinstance(a, str) and a.startswith(self.work) else str(a)
                          for a in args] + ["--threads", str(THREADS)]
        result = {"rc": proc.returncode, "stderr": proc.stderr.strip(), "report": rep, "command": " ".join(shown)}
        if expect_ok and proc.returncode != 0:
            msg = f"{result['command']} failed (exit {proc.returncode}): {proc.stderr.strip()[-600:]}"
            self.failures.append(msg)
            raise RuntimeError(msg)
        return result


def warnings_of(result):
    rep = result.get("report") or {}
    return rep.get("warnings", [])


def axes_of(result):
    rep = result.get("report") or {}
    return (rep.get("results") or {}).get("axes")


# ---------------------------------------------------------------------------------------------------
# 1. Gibbs overshoot at a step edge


def gibbs_methods():
    out = [{"id": f"freq-{w}", "label": f"freq, --window {w}", "args": ["--method", "freq", "--window", w]}
           for w in ("none", "welch", "hann", "blackman")]
    out += [{"id": k, "label": k, "args": ["--method", k]} for k in ("linear", "cubic", "lanczos", "bspline3")]
    return out


def crossing(t, y, level, edge):
    """Position where y crosses `level` going up, nearest to the edge (linear between output samples)."""
    best = None
    for i in range(len(y) - 1):
        if y[i] < level <= y[i + 1]:
            x = t[i] + (level - y[i]) / (y[i + 1] - y[i]) * (t[i + 1] - t[i])
            if best is None or abs(x - edge) < abs(best - edge):
                best = x
    return best


def mode_gibbs(run, cfg):
    n = cfg["gibbs_length"]
    path = run.path("gibbs_step.nrrd")
    samples = (np.arange(n) >= n // 2).astype(np.float64)  # 0 then 1: the edge lies between n/2-1 and n/2
    write_volume(path, samples[None, None, :])
    edge = n // 2 - 0.5
    rows = []
    for m in cfg["gibbs_factors"]:
        for meth in gibbs_methods():
            out = run.path("gibbs_out.nrrd")
            r = run.run("resample-iso", [path, "-o", out, "--factor", f"{m:g},1,1"] + meth["args"])
            y3, _, pos = read_volume(out)
            t, y = pos[0], y3[0, 0, :]
            ideal = (t > edge).astype(np.float64)
            err = np.abs(y - ideal)
            far = np.abs(t - edge) >= 1.0
            ripple = float(np.max(np.abs(t - edge)[far & (err > 0.01)])) if np.any(far & (err > 0.01)) else 0.0
            t10, t90 = crossing(t, y, 0.1, edge), crossing(t, y, 0.9, edge)
            rows.append({"factor": m, "method": meth["id"], "label": meth["label"], "command": r["command"],
                         "overshoot_pct": 100.0 * (float(y.max()) - 1.0), "undershoot_pct": -100.0 * float(y.min()),
                         "ripple_extent_samples": ripple,
                         "rise_10_90_samples": (t90 - t10) if t10 is not None and t90 is not None else None,
                         "axes": axes_of(r), "warnings": warnings_of(r)})
    return {"description": "A sampled unit step (0 for i < n/2, 1 from n/2 on) along x, magnified along x by "
                           "resample-iso (default --boundary mirror, so the beam ends are flat and the only edge is "
                           "the step). Overshoot = (max - 1) in % of the step, undershoot = -min in %; ripple extent "
                           "= farthest output sample (input samples from the edge, beyond 1) still more than 1 % "
                           "of the step away from the ideal step; rise = 10-90 % rise distance in input samples "
                           "(what a window costs in sharpness).",
            "input": {"length": n, "step_at": edge, "file": os.path.basename(path)}, "rows": rows}


# ---------------------------------------------------------------------------------------------------
# 2. Wrap-around with --boundary periodic


def end_to_end_jump(beams):
    """libresample/separable_resample.cpp end_to_end_jump, re-implemented: RMS over beams of (last - first)
    divided by the RMS step between neighbours (beams: array [beam, sample])."""
    ends = beams[:, -1] - beams[:, 0]
    steps = np.diff(beams, axis=1)
    typical = math.sqrt(float(np.mean(steps * steps)))
    end = math.sqrt(float(np.mean(ends * ends)))
    return end / typical if typical > 0 else (1e9 if end > 0 else 0.0)


def wrap_beams(n, count, rng):
    """Smooth non-periodic beams: sums of cosines at non-integer frequencies (0.02-0.25 cycles/sample), each
    minus the ramp that joins its ends (so the jump starts at 0). Returns a callable f(t, ramp) -> [beam, t]."""
    terms = []
    for _ in range(count):
        f = rng.uniform(0.02, 0.25, 6)
        a = rng.uniform(0.5, 1.0, 6)
        p = rng.uniform(0.0, 2 * math.pi, 6)
        terms.append((f, a, p))
    signs = rng.choice([-1.0, 1.0], count)
    c = 0.5 * (n - 1)

    def g(t, b):
        f, a, p = terms[b]
        return np.sum(a[:, None] * np.cos(2 * math.pi * f[:, None] * t[None, :] + p[:, None]), axis=0)

    ends = [g(np.array([n - 1.0]), b)[0] - g(np.array([0.0]), b)[0] for b in range(count)]

    def base(t, b):
        return g(t, b) - ends[b] * (t - c) / (n - 1)

    grid = np.arange(n, dtype=np.float64)
    delta0 = math.sqrt(float(np.mean(np.diff(np.array([base(grid, b) for b in range(count)]), axis=1) ** 2)))

    def beams(t, ramp):
        """ramp: the added end-to-end difference, in units of delta0 (the base's typical neighbour step)."""
        return np.array([base(t, b) + signs[b] * ramp * delta0 * (t - c) / (n - 1) for b in range(count)])

    return beams, delta0


def mode_wraparound(run, cfg):
    rng = np.random.default_rng(SEED + 2)
    sizes = []
    for n in cfg["wrap_lengths"]:
        count = cfg["wrap_beams"]
        beams, delta0 = wrap_beams(n, count, rng)
        grid = np.arange(n, dtype=np.float64)
        rows = []
        for ramp in cfg["wrap_ramps"]:
            data = beams(grid, ramp)  # [beam, x]
            jump = end_to_end_jump(data)
            path = run.path(f"wrap_{n}.nrrd")
            write_volume(path, data[None, :, :])
            typical = math.sqrt(float(np.mean(np.diff(data, axis=1) ** 2)))
            row = {"ramp_in_base_steps": ramp, "jump": jump, "boundaries": {}}
            for boundary in ("periodic", "mirror", "bridge", "window"):
                out = run.path("wrap_out.nrrd")
                r = run.run("resample-iso", [path, "-o", out, "--factor", f"{cfg['wrap_factor']:g},1,1", "--method", "freq", "--window",
                                             "none", "--boundary", boundary])
                y3, _, pos = read_volume(out)
                t = pos[0]
                truth = beams(t, ramp)
                err = y3[0] - truth
                edge = (t < EDGE_SAMPLES) | (t > n - 1 - EDGE_SAMPLES)
                scale = rms(beams(t, 0.0))  # the base signal's RMS: one fixed scale for the whole sweep
                entry = {"command": r["command"], "edge_rel_rms": rms(err[:, edge]) / scale,
                         "interior_rel_rms": rms(err[:, ~edge]) / scale,
                         "max_abs_edge_in_steps": float(np.max(np.abs(err[:, edge]))) / typical,
                         "warnings": warnings_of(r)}
                ej = ((r["report"] or {}).get("results") or {}).get("end_to_end_jump")
                if ej is not None:
                    entry["tool_end_to_end_jump"] = ej.get("0")
                row["boundaries"][boundary] = entry
            rows.append(row)
            log(f"wraparound n={n} jump {jump:.2f}: periodic {row['boundaries']['periodic']['edge_rel_rms']:.2e}, "
                f"mirror {row['boundaries']['mirror']['edge_rel_rms']:.2e}")
        sizes.append({"length": n, "beams": count, "base_typical_step": delta0, "rows": rows})
    return {"description": f"{cfg['wrap_beams']} beams along x per volume (n x beams x 1), each a sum of 6 cosines at "
                           "random non-integer frequencies 0.02-0.25 cycles/sample minus the ramp joining its ends, "
                           "plus a ramp of +-R base steps end to end (R swept): smooth, non-periodic, with a growing "
                           "end-to-end jump J (libresample's end_to_end_jump: RMS over beams of last - first, over "
                           "the RMS neighbour step; the tool's own value from its --report is kept beside it). "
                           f"resample-iso --factor {cfg['wrap_factor']:g},1,1 --method freq --window none --boundary B. Errors vs the "
                           f"analytic beams: RMS over the edge region (output samples within {EDGE_SAMPLES} input "
                           "samples of an end) and the interior, both over the RMS of the base signal (R = 0; one "
                           "scale for the whole sweep); max edge error in "
                           "typical neighbour steps.",
            "factor": cfg["wrap_factor"], "edge_samples": EDGE_SAMPLES, "sizes": sizes}


# ---------------------------------------------------------------------------------------------------
# 3. FVR aliasing and dishing vs padding and kernel (conventions of tests/bench/fvr_bench.py)

FVR_VIEWS = {"x": (1.0, 0.0, 0.0), "oblique": (1.0, 2.0, 3.0), "frontal": (0.0, 1.0, 0.0)}
FVR_UP = (0.0, 0.0, 1.0)
FVR_ERROR_VIEWS = ["x", "oblique"]
PROFILE_Z = -0.25  # phantom units: the frontal row through both small ellipsoids (fvr_bench.py)


def csv3(v):
    return ",".join(f"{c:.17g}" for c in v)


def detector_width(n):
    """fvr_bench.py: odd width covering the volume's diagonal."""
    return 2 * int(math.ceil(n * math.sqrt(3.0) / 2.0)) + 1


def read_image(path):
    import nrrd

    a, h = nrrd.read(path)
    return np.asarray(a[:, :, 0] if a.ndim == 3 else a, dtype=np.float64), h


def fvr_rel_rms(a, exact):
    return float(np.linalg.norm(a - exact) / np.linalg.norm(exact))


def fvr_aliasing(a, exact):
    """fvr_bench.py: energy where the exact projection is 0, over the exact energy."""
    outside = exact == 0.0
    return float(np.sum(a[outside] ** 2) / np.sum(exact ** 2))


def fvr_profile_row(header, n, spacing=1.0):
    origin = np.asarray(header["space origin"], float)
    sd = np.asarray(header["space directions"], float)
    z = PROFILE_Z * n * spacing / 2.0
    rows = origin[2] + sd[1][2] * np.arange(header["sizes"][1])
    row = int(np.argmin(np.abs(rows - z)))
    right = sd[0] / np.linalg.norm(sd[0])
    cols = origin + np.outer(np.arange(header["sizes"][0]), sd[0]) + row * sd[1]
    return row, cols @ right


def fvr_dishing(profile, exact_profile, positions):
    """fvr_bench.py: mean computed/exact over the outer sixth on each side of the object's profile."""
    inside = exact_profile > 0.05 * exact_profile.max()
    lo, hi = positions[inside].min(), positions[inside].max()
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    outer = inside & (np.abs(positions - centre) >= 2.0 / 3.0 * half)
    return float(np.mean(profile[outer] / exact_profile[outer]))


def mode_fvr(run, cfg):
    sizes = []
    for n in cfg["fvr_sizes"]:
        w = detector_width(n)
        vol = run.path(f"head{n}.nrrd")
        rv = run.run("fovea-phantom", ["head", "--size", n, "--spacing", "1", "--supersample", "2", "-o", vol])
        exact = {}
        exact_cmds = {}
        for v, d in FVR_VIEWS.items():
            p = run.path(f"exact{n}_{v}.nrrd")
            r = run.run("fovea-phantom", ["head", "--project", "--size", n, "--spacing", "1", "--direction", csv3(d), "--up",
                                    csv3(FVR_UP), "--detector", w, "--extent", w, "-o", p])
            exact[v] = read_image(p)
            exact_cmds[v] = r["command"]
        row_index, positions = fvr_profile_row(exact["frontal"][1], n)
        ex_prof = exact["frontal"][0][:, row_index]
        rows = []
        settings = [(i, p) for i in cfg["fvr_interps"] for p in cfg["fvr_pads"]] + [("raysum", None)]
        for interp, pad in settings:
            entry = {"interp": interp, "pad": pad, "views": {}, "warnings": []}
            for v in list(FVR_VIEWS) + ["frontal-keep"]:
                if interp == "raysum" and v == "frontal-keep":
                    continue
                view = "frontal" if v == "frontal-keep" else v
                out = run.path("fvr_out.nrrd")
                args = [vol, "-o", out, "--direction", csv3(FVR_VIEWS[view]), "--up", csv3(FVR_UP), "--detector", w,
                        "--pixel", "1"]
                args += ["--method", "raysum"] if interp == "raysum" else ["--interp", interp, "--pad", f"{pad:g}"]
                if v == "frontal-keep":
                    args.append("--keep-outside")
                r = run.run("fvr-project", args)
                img, _ = read_image(out)
                e = exact[view][0]
                if v == "frontal-keep":
                    entry["aliasing_keep_outside"] = fvr_aliasing(img, e)
                    continue
                entry["views"][v] = {"rel_rms": fvr_rel_rms(img, e), "command": r["command"]}
                entry["warnings"] += [x for x in warnings_of(r) if x not in entry["warnings"]]
                if v == "frontal":
                    entry["dishing"] = fvr_dishing(img[:, row_index], ex_prof, positions)
                    entry["aliasing"] = fvr_aliasing(img, e)
            entry["rel_rms_mean"] = float(np.mean([entry["views"][v]["rel_rms"] for v in FVR_ERROR_VIEWS]))
            rows.append(entry)
        log(f"fvr {n}^3: " + ", ".join(f"{e['interp']}/{e['pad']}: {e['rel_rms_mean']:.3f}" for e in rows))
        sizes.append({"n": n, "detector": w, "volume_command": rv["command"], "exact_commands": exact_cmds,
                      "profile_row": row_index, "rows": rows})
        os.remove(vol)
    return {"description": "Head phantom `fovea-phantom head --size N --spacing 1 --supersample 2` (no smoothing), exact "
                           "parallel-beam projections by `fovea-phantom head --project` on the same detector (odd width "
                           "covering the diagonal, 1 mm pixels, up = +z), projections by `fvr-project --interp I --pad "
                           "P` (and --method raysum as the floor set by the phantom's own voxelisation). rel_rms = "
                           "||computed - exact|| / ||exact|| over the detector, views (1,0,0) and (1,2,3); "
                           "rel_rms_mean = their mean. Frontal view (0,1,0): dishing = mean computed/exact over the "
                           "outer sixth on each side of the row through the small ellipsoids (z = -0.25; 1 = none), "
                           "aliasing = energy where the exact projection is 0 over the exact energy (with fvr-project's "
                           "default zeroing of pixels whose rays miss the volume, and with --keep-outside); the "
                           "definitions of tests/bench/fvr_bench.py. At --pad 1 the axis-aligned views' slice samples "
                           "fall on the padded spectrum's grid points (slice step F0/2 = the padded grid's step), so "
                           "every interpolation gives the same image there; the oblique view (1,2,3) is the one that "
                           "separates the kernels at pad 1.",
            "views": {k: list(v) for k, v in FVR_VIEWS.items()}, "up": list(FVR_UP), "sizes": sizes}


# ---------------------------------------------------------------------------------------------------
# 4. chirp-z precision vs length


def periodic_terms(n, count, rng, max_fraction=0.4):
    """Integer cycle counts k (1 .. max_fraction n) with amplitudes and phases: exactly periodic over n samples and
    band-limited below n/2, so the trigonometric interpolant of the samples IS the function."""
    kmax = max(1, int(math.floor(max_fraction * n)))
    k = rng.integers(1, kmax + 1, count)
    a = rng.uniform(0.5, 1.0, count)
    p = rng.uniform(0.0, 2 * math.pi, count)
    return k, a, p


def periodic_eval(terms, n, t):
    k, a, p = terms
    return np.sum(a[:, None] * np.cos(2 * math.pi * k[:, None] * t[None, :] / n + p[:, None]), axis=0)


CHIRPZ_RUNS = [  # id, --fft, factor, boundary
    ("fftw-x2-periodic", "fftw", 2.0, "periodic"),
    ("chirpz-x2-periodic", "chirpz", 2.0, "periodic"),
    ("chirpz-x3.2-periodic", "chirpz", 3.2, "periodic"),
    ("fftw-x2-mirror", "fftw", 2.0, "mirror"),
    ("chirpz-x2-mirror", "chirpz", 2.0, "mirror"),
]


def mode_chirpz(run, cfg):
    rng = np.random.default_rng(SEED + 4)
    beams = cfg["chirpz_beams"]
    rows = []
    for n in cfg["chirpz_lengths"]:
        terms = [periodic_terms(n, 8, rng) for _ in range(beams)]
        grid = np.arange(n, dtype=np.float64)
        data = np.array([periodic_eval(tb, n, grid) for tb in terms])
        path = run.path("chirpz_in.nrrd")
        write_volume(path, data[None, :, :])
        data32 = data.astype(np.float32).astype(np.float64)
        row = {"length": n, "input_rounding_rel_rms": rms(data32 - data) / rms(data), "runs": {}}
        outputs = {}
        for rid, fft, factor, boundary in CHIRPZ_RUNS:
            out = run.path("chirpz_out.nrrd")
            r = run.run("resample-iso", [path, "-o", out, "--factor", f"{factor:g},1,1", "--method", "freq", "--fft", fft, "--boundary",
                                         boundary, "--window", "none"])
            y3, _, pos = read_volume(out)
            t = pos[0]
            truth = np.array([periodic_eval(tb, n, t) for tb in terms])
            ax = (axes_of(r) or [{}])[0]
            e = {"command": r["command"], "operation": ax.get("operation"), "transform_length": ax.get("transform_length"),
                 "output_length": int(len(t))}
            if boundary == "periodic":
                e["rel_rms_vs_truth"] = rms(y3[0] - truth) / rms(truth)
                e["max_abs_rel_vs_truth"] = float(np.max(np.abs(y3[0] - truth))) / float(np.max(np.abs(truth)))
            outputs[rid] = y3[0]
            row["runs"][rid] = e
        row["chirpz_vs_fftw_x2_periodic"] = rms(outputs["chirpz-x2-periodic"] - outputs["fftw-x2-periodic"]) / rms(
            outputs["fftw-x2-periodic"])
        row["chirpz_vs_fftw_x2_mirror"] = rms(outputs["chirpz-x2-mirror"] - outputs["fftw-x2-mirror"]) / rms(
            outputs["fftw-x2-mirror"])
        rows.append(row)
        log(f"chirpz n={n}: chirpz x2 {row['runs']['chirpz-x2-periodic']['rel_rms_vs_truth']:.2e}, x3.2 "
            f"{row['runs']['chirpz-x3.2-periodic']['rel_rms_vs_truth']:.2e}, fftw x2 "
            f"{row['runs']['fftw-x2-periodic']['rel_rms_vs_truth']:.2e}")
    return {"description": f"{beams} beams along x of length n, each a sum of 8 cosines with integer cycle counts "
                           "1..0.4 n over the beam (exactly periodic and band-limited: the trigonometric interpolant "
                           "of the samples is the function itself), resample-iso --factor F,1,1 --window none --fft "
                           "fftw|chirpz --boundary periodic|mirror. rel_rms_vs_truth = RMS(output - analytic) / "
                           "RMS(analytic) (periodic only: with mirror the extension is not band-limited and the "
                           "analytic function is no longer the exact answer, so chirp-z is compared with FFTW there). "
                           "The float32 rounding of the input alone is input_rounding_rel_rms.",
            "beams": beams, "runs": [{"id": a, "fft": b, "factor": c, "boundary": d} for a, b, c, d in CHIRPZ_RUNS],
            "rows": rows}


# ---------------------------------------------------------------------------------------------------
# 5. Shear factorization near 180 degrees (rotate-scaled)

ROT_TERMS_2D = [((0.0, 0.0), 1.0, 0.0), ((0.8, 0.3), 0.8, 0.3), ((-0.25, 0.9), 0.6, 1.1), ((0.35, -0.2), 0.5, -0.7)]
ROT_TERMS_3D = [((0.0, 0.0, 0.0), 1.0, 0.0), ((0.8, 0.3, -0.2), 0.8, 0.3), ((-0.25, 0.9, 0.3), 0.6, 1.1),
                ((0.35, -0.2, 0.9), 0.5, -0.7)]
ROT_CYCLES = 0.15  # cycles per mm of every non-constant cosine term (rotate_bench.py's object)
ROT_BOUND = sum(t[1] for t in ROT_TERMS_2D)


def rot_object(points, sigma, dims):
    """Band-limited object at physical points (N x 3): Gaussian window (sigma mm; z ignored in 2-D) times cosines;
    centred at the origin. Spectrum: 0.15 cycles/mm blurred by 1/(2 pi sigma): far below 0.5 cycles/mm."""
    q = sum((points[:, a] / sigma) ** 2 for a in range(dims))
    s = np.zeros(len(points))
    for f, amp, phase in (ROT_TERMS_2D if dims == 2 else ROT_TERMS_3D):
        f = np.array(f, dtype=np.float64)
        nf = np.linalg.norm(f)
        if nf > 0:
            f = f * (ROT_CYCLES / nf)
        s += amp * np.cos(2 * math.pi * points[:, :dims] @ f + phase)
    return np.exp(-0.5 * q) * s


def rot_input(path, n, dims):
    nz = n if dims == 3 else 1
    sigma = n / 11.0  # the window is below 3e-7 of the peak at the faces
    origin = [-(n - 1) / 2.0, -(n - 1) / 2.0, -(nz - 1) / 2.0]
    geometry = {"size": [n, n, nz], "spacing": [1.0] * 3, "origin": origin, "direction": np.eye(3).tolist()}
    data = np.empty((nz, n, n))
    for k in range(nz):
        data[k] = rot_object(grid_points(geometry, k), sigma, dims).reshape(n, n)
    write_volume(path, data, origin=origin)
    return sigma


def rot_error(path, report_chain, sigma, dims):
    """RMS error over the output grid against object(T1(T2(...(y)))) (each T: output -> input points), over the
    object's bound (sum of its amplitudes)."""
    out, geometry, _ = read_volume(path)
    total, count = 0.0, 0
    for k in range(geometry["size"][2]):
        y = grid_points(geometry, k)
        for tr in reversed(report_chain):  # the last run's transform first
            y = y @ np.array(tr["matrix"]).T + np.array(tr["offset"])
        d = out[k].ravel() - rot_object(y, sigma, dims)
        total += float(d @ d)
        count += d.size
    return math.sqrt(total / count) / ROT_BOUND


def rotate_once(run, inp, out, axis_args, method):
    r = run.run("rotate-scaled", [inp, "-o", out] + axis_args + ["--center", "0,0,0", "--method", method])
    res = (r["report"] or {}).get("results", {})
    return r, res.get("transform"), res.get("factorization")


def mode_rotation(run, cfg):
    out = {"description": "rotate-scaled --rotate 0,0,A (about z, scale 1, --center 0,0,0) on a 2-D (n x n x 1) "
                          "band-limited object (rotate_bench.py's: Gaussian window sigma = n/11 mm times cosines at "
                          "0.15 cycles/mm), and --axis 1,2,3 --angle A on the 3-D version (freq only). Single: "
                          "rotated once, compared with the analytic rotated object on the output grid (the report's "
                          "transform). Round trip: rotated by +A, then the result by -A. Error = RMS over the output "
                          "grid / the object's bound (sum of the amplitudes).", "planes": [], "oblique": None}
    n = cfg["rot_size"]
    inp = run.path("rot_in.nrrd")
    sigma = rot_input(inp, n, 2)
    rows = []
    for method in cfg["rot_methods"]:
        for angle in cfg["rot_angles"]:
            o1, o2 = run.path("rot_1.nrrd"), run.path("rot_2.nrrd")
            r1, t1, fac = rotate_once(run, inp, o1, ["--rotate", f"0,0,{angle:g}"], method)
            r2, t2, _ = rotate_once(run, o1, o2, ["--rotate", f"0,0,{-angle:g}"], method)
            rows.append({"method": method, "angle": angle, "single": rot_error(o1, [t1], sigma, 2),
                         "round_trip": rot_error(o2, [t1, t2], sigma, 2), "command": r1["command"],
                         "command_back": r2["command"],
                         "max_shear": (fac or {}).get("max_shear"),
                         "ninety_degree_split": (fac or {}).get("ninety_degree_split"),
                         "warnings": warnings_of(r1) + warnings_of(r2)})
        log(f"rotation {method}: " + ", ".join(f"{e['angle']:g}: {e['single']:.1e}/{e['round_trip']:.1e}"
                                               for e in rows if e["method"] == method))
    out["planes"] = {"n": n, "sigma_mm": sigma, "rows": rows}
    if cfg["rot3_angles"]:
        n3 = cfg["rot3_size"]
        inp3 = run.path("rot3_in.nrrd")
        sigma3 = rot_input(inp3, n3, 3)
        rows3 = []
        for angle in cfg["rot3_angles"]:
            o1, o2 = run.path("rot3_1.nrrd"), run.path("rot3_2.nrrd")
            r1, t1, fac = rotate_once(run, inp3, o1, ["--axis", "1,2,3", "--angle", f"{angle:g}"], "freq")
            r2, t2, _ = rotate_once(run, o1, o2, ["--axis", "1,2,3", "--angle", f"{-angle:g}"], "freq")
            rows3.append({"method": "freq", "angle": angle, "single": rot_error(o1, [t1], sigma3, 3),
                          "round_trip": rot_error(o2, [t1, t2], sigma3, 3), "command": r1["command"],
                          "command_back": r2["command"], "max_shear": (fac or {}).get("max_shear"),
                          "ninety_degree_split": (fac or {}).get("ninety_degree_split"),
                          "warnings": warnings_of(r1) + warnings_of(r2)})
        log("rotation 3-D freq: " + ", ".join(f"{e['angle']:g}: {e['single']:.1e}/{e['round_trip']:.1e}" for e in rows3))
        out["oblique"] = {"n": n3, "sigma_mm": sigma3, "axis": [1, 2, 3], "rows": rows3}
    return out


# ---------------------------------------------------------------------------------------------------
# 6. Extreme ratios, short axes, int16 clamping

EXTREME_FRACTIONS = [0.015, 0.04, 0.07, 0.155, 0.225, 0.3, 0.36, 0.43]  # cycles per input sample of the terms
EXTREME_METHODS = [("freq-periodic", ["--method", "freq", "--boundary", "periodic", "--window", "none"]),
                   ("freq-mirror", ["--method", "freq", "--window", "none"]),
                   ("freq-default", ["--method", "freq"]), ("linear", ["--method", "linear"]),
                   ("cubic", ["--method", "cubic"]), ("lanczos", ["--method", "lanczos"]),
                   ("bspline3", ["--method", "bspline3"])]
SPATIAL = ["linear", "cubic", "lanczos", "bspline3"]


def mode_extreme_ratio(run, cfg):
    n = cfg["extreme_length"]
    rng = np.random.default_rng(SEED + 6)
    ks = np.array(sorted({max(1, int(round(f * n))) for f in EXTREME_FRACTIONS}))
    beams = cfg["extreme_beams"]
    amps = rng.uniform(0.5, 1.0, (beams, len(ks)))
    phases = rng.uniform(0.0, 2 * math.pi, (beams, len(ks)))

    def evaluate(t, keep):
        return np.array([np.sum((amps[b] * keep)[:, None] * np.cos(2 * math.pi * ks[:, None] * t[None, :] / n
                                                                    + phases[b][:, None]), axis=0)
                         for b in range(beams)])

    grid = np.arange(n, dtype=np.float64)
    path = run.path("extreme_in.nrrd")
    write_volume(path, evaluate(grid, np.ones(len(ks)))[None, :, :])
    rows = []
    for m in cfg["extreme_factors"]:
        n_out = max(1, int(math.floor(n * m + 0.5)))
        if np.any(2 * ks == n_out):
            raise RuntimeError(f"extreme ratio {m}: a term lies on the new Nyquist frequency")
        keep = (2 * ks < n_out).astype(np.float64)  # what a band-limiting minification keeps (all when magnifying)
        for mid, margs in EXTREME_METHODS:
            out = run.path("extreme_out.nrrd")
            r = run.run("resample-iso", [path, "-o", out, "--factor", f"{m:g},1,1"] + margs)
            y3, _, pos = read_volume(out)
            t = pos[0]
            truth = evaluate(t, keep)
            err = y3[0] - truth
            interior = (t >= EDGE_SAMPLES) & (t <= n - 1 - EDGE_SAMPLES)
            rows.append({"factor": m, "method": mid, "command": r["command"], "output_length": int(len(t)),
                         "kept_terms": int(keep.sum()), "rel_rms": rms(err) / rms(truth),
                         "interior_rel_rms": rms(err[:, interior]) / rms(truth) if interior.any() else None,
                         "warnings": warnings_of(r)})
    log("extreme ratios: " + ", ".join(f"{e['method']}@{e['factor']:g}: {e['rel_rms']:.1e}" for e in rows
                                      if e["method"] in ("freq-periodic", "cubic")))
    return {"description": f"{beams} beams along x of {n} samples, each a sum of cosines with integer cycle counts "
                           f"{', '.join(map(str, ks))} over the beam (exactly periodic, band-limited up to "
                           f"{ks.max() / n:.2f} cycles/sample), resample-iso --factor F,1,1 with each method "
                           "(freq-periodic and freq-mirror with --window none: the method itself; freq-default = "
                           "mirror and --window auto, i.e. welch from x2 on, which attenuates content near the input's "
                           "Nyquist frequency on purpose). Truth: "
                           "the analytic function at the output positions, keeping only the terms below the output's "
                           "Nyquist frequency (2k < output length) when minifying - what an alias-free minification "
                           "must give. rel_rms = RMS(error) / RMS(truth); interior leaves out output samples within "
                           f"{EDGE_SAMPLES} input samples of an end.",
            "length": n, "cycles": [int(k) for k in ks], "beams": beams, "rows": rows}


SHORT_METHODS = [("freq-mirror", ["--method", "freq"]), ("freq-periodic", ["--method", "freq", "--boundary", "periodic"]),
                 ("freq-bridge", ["--method", "freq", "--boundary", "bridge"]),
                 ("freq-window", ["--method", "freq", "--boundary", "window"]),
                 ("nearest", ["--method", "nearest"]), ("linear", ["--method", "linear"]),
                 ("cubic", ["--method", "cubic"]), ("lanczos", ["--method", "lanczos"]),
                 ("bspline3", ["--method", "bspline3"])]


def mode_short_axis(run, cfg):
    rows = []
    for n in cfg["short_lengths"]:
        ramp = np.arange(n, dtype=np.float64)  # value = z index: the simplest smooth non-constant content
        data = np.broadcast_to(ramp[:, None, None], (n, 4, 4)).copy()
        path = run.path(f"short_{n}.nrrd")
        write_volume(path, data)
        for mid, margs in SHORT_METHODS:
            out = run.path("short_out.nrrd")
            r = run.run("resample-iso", [path, "-o", out, "--factor", "1,1,2"] + margs, expect_ok=False)
            e = {"length": n, "method": mid, "command": r["command"], "rc": r["rc"], "warnings": warnings_of(r)}
            if r["rc"] != 0:
                e["stderr"] = r["stderr"].splitlines()[-1] if r["stderr"] else ""
            else:
                y3, _, pos = read_volume(out)
                z = pos[2]
                y = y3[:, 0, 0]
                spread = float(np.max(np.abs(y3 - y[:, None, None])))  # every beam holds the same ramp
                rng_in = max(n - 1, 1)
                hull = (z >= 0) & (z <= n - 1)
                e.update({"output_length": int(len(z)), "positions": [float(v) for v in z] if n <= 4 else None,
                          "values": [float(v) for v in y] if n <= 4 else None,
                          "overshoot_of_range": max(0.0, float(y.max()) - (n - 1), -float(y.min())) / rng_in,
                          "max_error_in_hull_of_range": float(np.max(np.abs(y[hull] - z[hull]))) / rng_in
                          if hull.any() else None, "beams_differ_by": spread})
            rows.append(e)
    return {"description": "A ramp along z (value = z index, the same on every beam of a 4 x 4 x n volume), "
                           "resample-iso --factor 1,1,2 (only z is resampled) with each method and freq boundary. "
                           "overshoot_of_range = largest excursion beyond [0, n-1] over the range n-1 (for n = 1: over "
                           "1); max_error_in_hull_of_range = max |output - z| at output positions inside [0, n-1] over "
                           "n-1 (the ramp is the smooth truth there; outside the hull there is no single right answer).",
            "rows": rows}


INT16_MAX, INT16_MIN = 32767, -32768


def mode_int16(run, cfg):
    rows = []
    n = 32
    for height in cfg["int16_heights"]:
        samples = np.where(np.arange(n) >= n // 2, float(height), 0.0)
        data = np.broadcast_to(samples[None, None, :], (1, 8, n)).copy()
        path = run.path("int16_in.nrrd")
        write_volume(path, data)
        for mid, margs in (("freq", ["--method", "freq"]), ("freq-window-none", ["--method", "freq", "--window", "none"]),
                           ("cubic", ["--method", "cubic"]), ("lanczos", ["--method", "lanczos"])):
            fo, io_ = run.path("int16_float.nrrd"), run.path("int16_int.nrrd")
            run.run("resample-iso", [path, "-o", fo, "--factor", "2,1,1"] + margs)
            ri = run.run("resample-iso", [path, "-o", io_, "--factor", "2,1,1", "--type", "int16"] + margs)
            yf, _, _ = read_volume(fo)
            yi, _, _ = read_volume(io_)
            rounded = np.round(yf)  # a sample within 0.5 of the range rounds into it: not clamped
            outside = int(np.sum((rounded > INT16_MAX) | (rounded < INT16_MIN) | ~np.isfinite(yf)))
            reported = None
            for w in warnings_of(ri):
                mm = re.search(r"(\d+) of (\d+) samples were outside the int16 range", w)
                if mm:
                    reported = int(mm.group(1))
            expected = np.clip(np.round(yf), INT16_MIN, INT16_MAX)
            rows.append({"step_height": height, "method": mid, "command": ri["command"],
                         "float_max": float(yf.max()), "float_min": float(yf.min()),
                         "float_samples_outside_int16": outside, "reported_clamped": reported,
                         "samples": int(yf.size), "max_abs_int_vs_rounded_float": float(np.max(np.abs(yi - expected))),
                         "warnings": warnings_of(ri)})
    return {"description": "A step from 0 to H along x (32 samples, 8 beams), resample-iso --factor 2,1,1, once as "
                           "float and once --type int16. reported_clamped is the count in the int16 run's warning "
                           "(--report), float_samples_outside_int16 the float output's samples whose rounded value lies beyond "
                           "[-32768, 32767]; max_abs_int_vs_rounded_float compares the int16 output with the float output "
                           "rounded and clamped here.", "rows": rows}


GRADIENT_ESTIMATORS = [("central", ["--estimator", "central"]), ("intermediate", ["--estimator", "intermediate"]),
                       ("cubic-deriv", ["--estimator", "cubic-deriv"]), ("bspline3-deriv", ["--estimator", "bspline3-deriv"]),
                       ("ideal-trunc w=4", ["--estimator", "ideal-trunc", "--width", "4"]),
                       ("ideal-trunc w=6", ["--estimator", "ideal-trunc", "--width", "6"]),
                       ("ideal-trunc w=10", ["--estimator", "ideal-trunc", "--width", "10"]),
                       ("goss", ["--estimator", "goss"]), ("spectral", ["--estimator", "spectral"])]
GRADIENT_MARGIN = 8  # positions scored: at least this many input samples from either end of the beam


def read_gradient_x(path):
    """The x component of a gradient-shade --gradient-out NRRD ([z, y, x]) and the x positions of its grid."""
    import nrrd

    array, header = nrrd.read(path, index_order="C")
    kinds = header.get("kinds", [])
    if array.ndim != 4 or not kinds or kinds[0] not in ("vector", "3-vector", "covariant-vector"):
        raise RuntimeError(f"{path}: not a 3-component vector volume (kinds {kinds})")
    directions = [np.asarray(d, dtype=np.float64) for d in header["space directions"] if d is not None
                  and np.all(np.isfinite(np.asarray(d, dtype=np.float64)))]
    sizes = [int(v) for v in header["sizes"][1:]]
    x = float(header["space origin"][0]) + float(directions[0][0]) * np.arange(sizes[0], dtype=np.float64)
    return np.asarray(array[..., 0], dtype=np.float64), x


def mode_gradient(run, cfg):
    n = cfg["gradient_length"]
    rows = []
    for fraction in cfg["gradient_fractions"]:
        m = max(1, round(fraction * (n - 1)))
        w = math.pi * m / (n - 1)  # cos(w i) is its own whole-sample mirror extension: no boundary effect
        i = np.arange(n, dtype=np.float64)
        data = np.broadcast_to(np.cos(w * i)[None, None, :], (6, 6, n)).copy()
        path = run.path("gradient_in.nrrd")
        write_volume(path, data)
        for where, grid_args in (("voxels", []), ("between", ["--spacing", f"{cfg['gradient_spacing']:g},1,1"])):
            for eid, eargs in GRADIENT_ESTIMATORS:
                out = run.path("gradient_out.nrrd")
                r = run.run("gradient-shade", [path, "--gradient-out", out] + grid_args + eargs)
                gx, x = read_gradient_x(out)
                keep = (x >= GRADIENT_MARGIN) & (x <= n - 1 - GRADIENT_MARGIN)
                truth = -w * np.sin(w * x[keep])
                err = gx[:, :, keep] - truth[None, None, :]
                rows.append({"nyquist_fraction": w / math.pi, "omega": w, "where": where, "estimator": eid,
                             "command": r["command"], "positions": int(keep.sum()),
                             "rel_rms": rms(err) / rms(truth), "max_abs": float(np.max(np.abs(err)))})
    return {"description": f"f = cos(w x) along x ({n} x 6 x 6 samples, 1 mm; w = pi m / {n - 1}, so the whole-sample "
                           "mirror extension every estimator uses is f itself), w from smooth to near Nyquist. "
                           "gradient-shade --gradient-out with each estimator, at the voxels and on a grid of spacing "
                           f"{cfg['gradient_spacing']:g} mm along x (--spacing, positions between the voxels); "
                           "rel_rms = RMS of (d/dx estimate + w sin(w x)) over the RMS of w sin(w x), at the positions "
                           f"at least {GRADIENT_MARGIN} samples from the ends.", "rows": rows}


def gradient_losing_band(rows, estimator, where, against="central"):
    """The measured frequencies (fractions of Nyquist) at which `estimator` is less accurate than `against`."""
    err = {(r["estimator"], r["nyquist_fraction"]): r["rel_rms"] for r in rows if r["where"] == where}
    return [f for (e, f) in sorted(err, key=lambda k: k[1]) if e == estimator and err[(e, f)] > err[(against, f)]]


# ---------------------------------------------------------------------------------------------------
# Zones: every threshold derived from the measurements by an explicit rule


def interp_crossing(xs, ys, level, log_y=True):
    """x where the piecewise-linear curve (x, y or log y) crosses `level` between two consecutive points."""
    for i in range(len(xs) - 1):
        y0, y1 = ys[i], ys[i + 1]
        if (y0 - level) * (y1 - level) <= 0 and y0 != y1:
            if log_y and y0 > 0 and y1 > 0:
                f = (math.log(level) - math.log(y0)) / (math.log(y1) - math.log(y0))
            else:
                f = (level - y0) / (y1 - y0)
            return xs[i] + f * (xs[i + 1] - xs[i])
    return None


def zone_wrap(m):
    per_size = []
    for s in m["wraparound"]["sizes"]:
        rows = sorted(s["rows"], key=lambda r: r["jump"])
        js = [r["jump"] for r in rows]
        ratio = [r["boundaries"]["periodic"]["edge_rel_rms"] / r["boundaries"]["mirror"]["edge_rel_rms"] for r in rows]
        # the jump from which on periodic stays worse than WRAP_RATIO x mirror
        bad = [i for i in range(len(rows)) if all(ratio[j] > WRAP_RATIO for j in range(i, len(rows)))]
        thr = None
        if bad:
            i = bad[0]
            thr = js[i] if i == 0 else interp_crossing(js[i - 1:i + 1], ratio[i - 1:i + 1], WRAP_RATIO, log_y=False)
        absolute = [r["boundaries"]["periodic"]["edge_rel_rms"] for r in rows]
        alt = None
        bad = [i for i in range(len(rows)) if all(absolute[j] > WRAP_ABSOLUTE for j in range(i, len(rows)))]
        if bad:
            i = bad[0]
            alt = js[i] if i == 0 else interp_crossing(js[i - 1:i + 1], absolute[i - 1:i + 1], WRAP_ABSOLUTE, log_y=False)
        per_size.append({"length": s["length"], "jump_threshold": thr, "jumps": js, "ratio": ratio,
                         "alternative_jump_threshold": alt, "periodic_edge": absolute})
    ratio_found = [p["jump_threshold"] for p in per_size if p["jump_threshold"] is not None]
    alts = [p["alternative_jump_threshold"] for p in per_size if p["alternative_jump_threshold"] is not None]
    thr = round_sig(min(alts)) if alts else None
    ev = "; ".join(f"n={p['length']}: periodic edge RMS / signal RMS " + ", ".join(
        f"{e:.2g} at J={j:.2g}" for j, e in zip(p["jumps"], p["periodic_edge"])) + f" -> J* = "
        + (f"{p['alternative_jump_threshold']:.3g}" if p["alternative_jump_threshold"] is not None else "none")
        for p in per_size)
    return {"id": "resample.periodic_jump", "tool": "resample-iso",
            "condition": "--method freq --boundary periodic on an axis whose end-to-end jump (libresample "
                         "end_to_end_jump: RMS of last - first over the RMS neighbour step) exceeds the threshold",
            "threshold": thr,
            "criterion": f"smallest jump J from which on (for every larger measured J) periodic's edge-region RMS error "
                         f"exceeds {WRAP_ABSOLUTE:g} of the signal's RMS, linearly interpolated in J between the "
                         "bracketing measurements; the minimum over the beam lengths measured; 2 significant digits",
            "evidence": ev,
            "alternative": {"criterion": f"smallest jump from which on periodic's edge-region RMS error is more than "
                                         f"{WRAP_RATIO:g}x mirror's; the minimum over the lengths; 2 significant digits",
                            "threshold": round_sig(min(ratio_found)) if ratio_found else None,
                            "evidence": "; ".join(f"n={p['length']}: periodic/mirror edge RMS " + ", ".join(
                                f"{r:.2g} at J={j:.2g}" for j, r in zip(p["jumps"], p["ratio"])) for p in per_size)},
            "warning": (f"axis N: its first and last samples differ by J x the typical neighbour step (over {thr:g}): "
                        "--boundary periodic wraps that jump around and rings near both ends; --boundary mirror avoids "
                        "it") if thr is not None else None,
            "per_size": per_size}


def fvr_thresholds(m, interp, rule):
    """Per size: the pad below which `interp`'s mean error exceeds the rule's limit. rule "default": FVR_DEFAULT_RATIO x
    the error of fvr-project's defaults (bspline3, pad 0.5) on the same volume; rule "own": FVR_PAD_RATIO x the same
    interpolation's error at the largest measured pad. The crossing is interpolated (linear in pad, log-linear in
    error) between the largest pad above the limit and the next one."""
    out = []
    for s in m["fvr"]["sizes"]:
        rows = sorted([r for r in s["rows"] if r["interp"] == interp], key=lambda r: r["pad"])
        pads = [r["pad"] for r in rows]
        errs = [r["rel_rms_mean"] for r in rows]
        if rule == "default":
            ref = next(r["rel_rms_mean"] for r in s["rows"] if (r["interp"], r["pad"]) == FVR_DEFAULT)
            level = FVR_DEFAULT_RATIO * ref
        else:
            ref = errs[-1]
            level = FVR_PAD_RATIO * ref
        above = [i for i in range(len(rows)) if errs[i] > level]
        thr = None
        if above:
            i = max(above)
            thr = pads[-1] if i == len(rows) - 1 else interp_crossing(pads[i:i + 2], errs[i:i + 2], level)
        out.append({"n": s["n"], "threshold": thr, "pads": pads, "errors": errs, "reference_error": ref,
                    "limit": level})
    return out


def fvr_overall(per_size):
    vals = [p["threshold"] for p in per_size if p["threshold"] is not None]
    return round_pad(max(vals)) if vals else None


def fvr_evidence(interp, per_size):
    return "; ".join(f"{interp} {p['n']}^3: " + ", ".join(f"{e:.3g} at pad {pd:g}" for pd, e in zip(p["pads"], p["errors"]))
                     + f" (limit {p['limit']:.3g}) -> " + (f"{p['threshold']:.3g}" if p["threshold"] is not None else "none")
                     for p in per_size)


def zone_fvr(m):
    interps = [i for i in ("linear", "cubic", "bspline3")
               if any(r["interp"] == i for s in m["fvr"]["sizes"] for r in s["rows"])]
    primary = {i: fvr_thresholds(m, i, "default") for i in interps}
    alt = {i: fvr_thresholds(m, i, "own") for i in interps}
    largest = max(r["pad"] for r in m["fvr"]["sizes"][0]["rows"] if r["pad"] is not None)
    crit = (f"per interpolation and volume size, the pad below which the mean relative RMS error (views (1,0,0) and "
            f"(1,2,3)) exceeds {FVR_DEFAULT_RATIO:g}x the error of fvr-project's defaults (--interp {FVR_DEFAULT[0]} "
            f"--pad {FVR_DEFAULT[1]:g}) on the same volume: the crossing between the largest measured pad above that "
            "limit and the next pad (linear in pad, log-linear in error); the maximum over the sizes measured, "
            "rounded to the nearest 0.05 (at least 0.05)")
    alt_crit = (f"error above {FVR_PAD_RATIO:g}x the same interpolation's "
                f"error at pad {largest:g}")
    zones = []
    t = fvr_overall(primary["linear"]) if "linear" in primary else None
    zones.append({"id": "fvr.linear_low_pad", "tool": "fvr-project",
                  "condition": "--interp linear with --pad below the threshold", "threshold": t,
                  "criterion": crit, "evidence": fvr_evidence("linear", primary.get("linear", [])),
                  "alternative": {"criterion": alt_crit, "threshold": fvr_overall(alt["linear"]),
                                  "evidence": fvr_evidence("linear", alt["linear"])} if "linear" in alt else None,
                  "warning": (f"--interp linear with --pad under {t:g}: aliasing makes the projection over "
                              f"{FVR_DEFAULT_RATIO:g}x less accurate than the defaults (--interp bspline3 --pad 0.5, "
                              "same cost per view); use them, or --pad 1") if t is not None else None})
    per = {i: fvr_overall(primary[i]) for i in interps}
    # The pad below which every interpolation is in its zone (None when some interpolation never is).
    allt = None if any(v is None for v in per.values()) else min(per.values())
    zones.append({"id": "fvr.low_pad", "tool": "fvr-project",
                  "condition": "--pad below the chosen --interp's threshold (by_interp); threshold = the pad below "
                               "which every interpolation is in its zone",
                  "threshold": allt, "by_interp": per,
                  "criterion": crit + "; threshold = the smallest of the per-interpolation thresholds (null when an "
                                      "interpolation has none in the measured range)",
                  "evidence": "; ".join(fvr_evidence(i, primary[i]) for i in interps if i != "linear"),
                  "alternative": {"criterion": alt_crit, "by_interp": {i: fvr_overall(alt[i]) for i in interps},
                                  "evidence": "; ".join(fvr_evidence(i, alt[i]) for i in interps if i != "linear")},
                  "warning": (f"--interp I with --pad P under L (I's measured limit): aliasing makes the projection over "
                              f"{FVR_DEFAULT_RATIO:g}x less accurate than the defaults (--interp bspline3 --pad 0.5)")
                  if any(v is not None for k, v in per.items() if k != "linear") else None})
    return zones


def zone_chirpz(m):
    rows = sorted(m["chirpz"]["rows"], key=lambda r: r["length"])
    ns = [r["length"] for r in rows]
    res = {}
    for rid in ("chirpz-x2-periodic", "chirpz-x3.2-periodic"):
        errs = [r["runs"][rid]["rel_rms_vs_truth"] for r in rows]
        bad = [i for i in range(len(rows)) if all(errs[j] > CHIRPZ_LIMIT for j in range(i, len(rows)))]
        res[rid] = {"threshold": ns[bad[0]] if bad else None, "errors": errs}
    found = [v["threshold"] for v in res.values() if v["threshold"] is not None]
    thr = min(found) if found else None
    worst = max(max(v["errors"]) for v in res.values())
    return {"id": "resample.chirpz_length", "tool": "resample-iso",
            "condition": "--fft chirpz (or auto falling back to chirp-z) along an axis longer than the threshold",
            "threshold": thr,
            "criterion": f"smallest measured axis length from which on (every longer length measured) chirp-z's relative "
                         f"RMS error against the analytic band-limited truth exceeds {CHIRPZ_LIMIT:g} (factors 2 and 3.2, "
                         f"--boundary periodic); lengths {ns[0]}-{ns[-1]}; null = never in that range",
            "evidence": "; ".join(f"{rid}: " + ", ".join(f"{e:.2g} at {n}" for n, e in zip(ns, v["errors"]))
                                  for rid, v in res.items()) + f"; worst {worst:.2g}",
            "warning": (f"axis of N samples (over {thr}) evaluated by chirp-z: expect relative errors above "
                        f"{CHIRPZ_LIMIT:g}") if thr is not None else None}


def zone_rotation(m):
    rows = [r for r in m["rotation"]["planes"]["rows"] if r["method"] == "freq"]
    out = {}
    for key in ("single", "round_trip"):
        far = [r[key] for r in rows if 20 <= 180 - r["angle"] <= 160 and r["angle"] % 90 != 0]
        base = max(far) if far else None
        near = [r for r in rows if 0 < 180 - r["angle"] < 20]
        bad = [180 - r["angle"] for r in near if base is not None and r[key] > ROTATE_RATIO * base]
        out[key] = {"baseline": base, "threshold": max(bad) if bad else None,
                    "near": [(r["angle"], r[key]) for r in near]}
    found = [v["threshold"] for v in out.values() if v["threshold"] is not None]
    thr = round_sig(max(found)) if found else None
    ev = "; ".join(f"{k}: worst away from 180 (20-160 deg from it, not a multiple of 90) {v['baseline']:.2g}, near 180 "
                   + ", ".join(f"{e:.2g} at {a:g}" for a, e in v["near"]) for k, v in out.items())
    ob = m["rotation"].get("oblique")
    if ob:
        ev += "; about (1,2,3): " + ", ".join(f"{r['single']:.2g} / {r['round_trip']:.2g} at {r['angle']:g}"
                                            for r in ob["rows"])
    return {"id": "rotate.near_180", "tool": "rotate-scaled",
            "condition": "--method freq rotation within the threshold (degrees) of 180",
            "threshold": thr,
            "criterion": f"largest measured angular distance from 180 deg (under 20) at which freq's error (single or "
                         f"round trip, about z) exceeds {ROTATE_RATIO:g}x its worst error at angles 20-160 deg from 180 "
                         "(multiples of 90 left out: they are exact permutations); null = no such angle",
            "evidence": ev,
            "warning": (f"rotation within {thr:g} degrees of 180: the shear factorization's error rises") if thr else None}


def zone_short_axis(m):
    rows = [r for r in m["short_axis"]["rows"] if r["method"] == "freq-mirror" and r["rc"] == 0 and r["length"] >= 2]
    rows.sort(key=lambda r: r["length"])
    ns = [r["length"] for r in rows]
    ov = [r["overshoot_of_range"] for r in rows]
    bad = [r["length"] for r in rows if r["overshoot_of_range"] > SHORT_AXIS_OVERSHOOT]
    thr = max(bad) + 1 if bad else None  # "fewer than thr samples"
    cub = {r["length"]: r for r in m["short_axis"]["rows"] if r["method"] == "cubic" and r["rc"] == 0}
    return {"id": "resample.short_axis", "tool": "resample-iso",
            "condition": "--method freq on a resampled axis of fewer than threshold samples", "threshold": thr,
            "criterion": f"freq (default mirror boundary) on a ramp: smallest axis length above every measured length "
                         f"whose excursion beyond the input's value range exceeds {100 * SHORT_AXIS_OVERSHOOT:g} % of "
                         "that range; null = none measured",
            "evidence": ", ".join(f"n={n}: overshoot {100 * o:.2g} %, in-hull error "
                                  f"{100 * r['max_error_in_hull_of_range']:.2g} % (cubic "
                                  f"{100 * cub[n]['max_error_in_hull_of_range']:.2g} %)" if n in cub else
                                  f"n={n}: overshoot {100 * o:.2g} %" for n, o, r in zip(ns, ov, rows)),
            "warning": (f"axis N has only n < {thr} samples: freq interpolates its mirrored samples with few "
                        f"frequencies and over/undershoots the input's range by over "
                        f"{100 * SHORT_AXIS_OVERSHOOT:g} %; use --method linear") if thr else None}


def zone_extreme(m):
    rows = m["extreme_ratio"]["rows"]
    factors = sorted({r["factor"] for r in rows if r["factor"] < 1})
    detail, bad = [], []
    for f in factors:
        fq = next(r["rel_rms"] for r in rows if r["factor"] == f and r["method"] == "freq-periodic")
        sp = min(r["rel_rms"] for r in rows if r["factor"] == f and r["method"] in SPATIAL)
        detail.append((f, fq, sp))
        if sp > EXTREME_RATIO * fq and sp > EXTREME_FLOOR:
            bad.append(f)
    thr = round_sig(max(bad)) if bad else None
    return {"id": "resample.extreme_ratio", "tool": "resample-iso",
            "condition": "a spatial kernel (--method linear|cubic|lanczos|bspline3) minifying (factor, or input over "
                         "output spacing, at or below the threshold) data with content above the new Nyquist "
                         "frequency", "threshold": thr,
            "criterion": f"largest measured minification factor at which the best spatial kernel's relative RMS error "
                         f"exceeds {EXTREME_RATIO:g}x freq's (periodic boundary) and {EXTREME_FLOOR:g}; test data "
                         f"with content up to {max(m['extreme_ratio']['cycles']) / m['extreme_ratio']['length']:.2f} "
                         "cycles/sample (so the threshold is where content that high starts to alias)",
            "evidence": "; ".join(f"x{f:g}: freq {fq:.2g}, best spatial {sp:.2g}" for f, fq, sp in detail),
            "warning": ("--method M minifies (factor F < 1) without low-pass filtering: components above the new "
                        "Nyquist frequency alias; --method freq removes them") if thr else None}


def derive_zones(m):
    zones = [zone_wrap(m)] + zone_fvr(m) + [zone_chirpz(m), zone_rotation(m), zone_short_axis(m), zone_extreme(m)]
    return zones


# ---------------------------------------------------------------------------------------------------
# Charts


def charts(results, out_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = results["measurements"]
    made = []

    def save(fig, name):
        path = os.path.join(out_dir, name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        made.append(path)

    # Ringing overshoot vs window, spatial kernels beside them.
    g = m["gibbs"]["rows"]
    factors = sorted({r["factor"] for r in g})
    methods = [x["id"] for x in gibbs_methods()]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    width = 0.8 / len(factors)
    for k, f in enumerate(factors):
        ov = [next(r["overshoot_pct"] for r in g if r["factor"] == f and r["method"] == mm) for mm in methods]
        rise = [next(r["rise_10_90_samples"] or 0 for r in g if r["factor"] == f and r["method"] == mm) for mm in methods]
        x = np.arange(len(methods)) + (k - (len(factors) - 1) / 2) * width
        axes[0].bar(x, ov, width, label=f"x{f:g}")
        axes[1].bar(x, rise, width, label=f"x{f:g}")
    for ax in axes:
        ax.set_xticks(np.arange(len(methods)))
        ax.set_xticklabels(methods, rotation=30, ha="right")
        ax.axvline(3.5, color="k", lw=0.6)
        ax.legend(title="magnification")
    axes[0].set_ylabel("overshoot, % of the step")
    axes[0].set_title("Ringing at a sampled step: freq windows | spatial kernels")
    axes[1].set_ylabel("10-90 % rise, input samples")
    axes[1].set_title("What the window costs: edge sharpness")
    fig.tight_layout()
    save(fig, "stability_ringing.png")

    # chirp-z error vs length.
    c = m["chirpz"]["rows"]
    ns = [r["length"] for r in c]
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for rid, lab in (("chirpz-x2-periodic", "chirp-z x2 vs truth"), ("chirpz-x3.2-periodic", "chirp-z x3.2 vs truth"),
                     ("fftw-x2-periodic", "FFTW x2 vs truth")):
        ax.loglog(ns, [max(r["runs"][rid]["rel_rms_vs_truth"], 1e-12) for r in c], marker="o", ms=3, label=lab)
    ax.loglog(ns, [max(r["chirpz_vs_fftw_x2_mirror"], 1e-12) for r in c], marker="s", ms=3, ls="--",
              label="chirp-z vs FFTW, x2 mirror")
    ax.loglog(ns, [max(r["input_rounding_rel_rms"], 1e-12) for r in c], color="gray", lw=0.8, label="float32 input rounding")
    ax.axhline(CHIRPZ_LIMIT, color="r", lw=0.8, ls=":", label=f"zone limit {CHIRPZ_LIMIT:g}")
    ax.set_xlabel("axis length (input samples)")
    ax.set_ylabel("relative RMS error")
    ax.set_title("resample-iso --method freq: chirp-z precision vs length")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, "stability_chirpz.png")

    # Wrap-around.
    w = m["wraparound"]["sizes"]
    fig, axes = plt.subplots(1, len(w), figsize=(6 * len(w), 4.2), squeeze=False)
    zw = next(z for z in results["zones"] if z["id"] == "resample.periodic_jump")
    for ax, s in zip(axes[0], w):
        rows = sorted(s["rows"], key=lambda r: r["jump"])
        js = [max(r["jump"], 1e-2) for r in rows]
        for b, col in (("periodic", "tab:red"), ("mirror", "tab:blue"), ("bridge", "tab:green"), ("window", "tab:purple")):
            ax.loglog(js, [r["boundaries"][b]["edge_rel_rms"] for r in rows], color=col, marker="o", ms=3,
                      label=f"{b}, edges")
            ax.loglog(js, [r["boundaries"][b]["interior_rel_rms"] for r in rows], color=col, ls="--", lw=0.8,
                      label=f"{b}, interior")
        if zw["threshold"] is not None:
            ax.axvline(zw["threshold"], color="k", ls=":", lw=0.8, label=f"zone J = {zw['threshold']:g}")
        ax.set_xlabel("end-to-end jump J (typical neighbour steps; 0 drawn at 0.01)")
        ax.set_ylabel("RMS error / RMS of the base signal")
        ax.set_title(f"--boundary on non-periodic beams, n = {s['length']}, x{m['wraparound']['factor']:g}")
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    save(fig, "stability_wraparound.png")

    # FVR error, dishing, aliasing vs pad.
    fs = m["fvr"]["sizes"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for s, ls in zip(fs, ("-", "--", ":")):
        interps = sorted({r["interp"] for r in s["rows"] if r["interp"] != "raysum"})
        for i, col in zip(interps, ("tab:blue", "tab:orange", "tab:green")):
            rows = sorted([r for r in s["rows"] if r["interp"] == i], key=lambda r: r["pad"])
            pads = [r["pad"] for r in rows]
            axes[0].semilogy(pads, [r["rel_rms_mean"] for r in rows], color=col, ls=ls, marker="o", ms=3,
                             label=f"{i}, {s['n']}^3")
            axes[1].plot(pads, [r["dishing"] for r in rows], color=col, ls=ls, marker="o", ms=3, label=f"{i}, {s['n']}^3")
            axes[2].semilogy(pads, [max(r["aliasing_keep_outside"], 1e-12) for r in rows], color=col, ls=ls, marker="o",
                             ms=3, label=f"{i}, {s['n']}^3")
        ray = next(r for r in s["rows"] if r["interp"] == "raysum")
        axes[0].axhline(ray["rel_rms_mean"], color="gray", ls=ls, lw=0.8, label=f"raysum, {s['n']}^3")
    axes[0].set_ylabel("relative RMS error vs exact (mean of 2 views)")
    axes[1].set_ylabel("dishing (outer/exact, 1 = none)")
    axes[2].set_ylabel("aliasing energy (--keep-outside)")
    for ax in axes:
        ax.set_xlabel("--pad")
        ax.legend(fontsize=7)
    axes[0].set_title("fvr-project error vs padding")
    axes[1].set_title("dishing, frontal view")
    axes[2].set_title("aliasing, frontal view")
    fig.tight_layout()
    save(fig, "stability_fvr.png")

    # Rotation vs angle.
    rr = m["rotation"]["planes"]["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for key, ax in zip(("single", "round_trip"), axes):
        for meth in sorted({r["method"] for r in rr}, key=lambda s: s != "freq"):
            pts = [(r["angle"], max(r[key], 1e-12)) for r in rr if r["method"] == meth]
            ax.semilogy([a for a, _ in pts], [e for _, e in pts], marker="o", ms=3, label=f"{meth}, about z")
        ob = m["rotation"].get("oblique")
        if ob:
            ax.semilogy([r["angle"] for r in ob["rows"]], [max(r[key], 1e-12) for r in ob["rows"]], marker="s", ms=3,
                        ls="--", label="freq, about (1,2,3)")
        ax.set_xlabel("angle, degrees")
        ax.set_title("single rotation" if key == "single" else "round trip +A, -A")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("RMS error / object bound (1e-12 drawn for 0)")
    fig.tight_layout()
    save(fig, "stability_rotation.png")

    # Extreme ratios.
    er = m["extreme_ratio"]["rows"]
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for mid, _ in EXTREME_METHODS:
        pts = sorted((r["factor"], max(r["rel_rms"], 1e-12)) for r in er if r["method"] == mid)
        ax.loglog([f for f, _ in pts], [e for _, e in pts], marker="o", ms=3, label=mid)
    ax.set_xlabel("--factor (magnification)")
    ax.set_ylabel("relative RMS error vs alias-free truth")
    ax.set_title("Extreme ratios on band-limited periodic beams")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, "stability_extreme.png")
    return [os.path.basename(p) for p in made]


# ---------------------------------------------------------------------------------------------------
# Markdown (generated from the JSON only)


def fmt(x, spec=".2g"):
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "nan"
    return format(x, spec)


def spatial_near_180(rows):
    """The spatial kernels' worst error 0-20 degrees from 180 over their worst error 20-160 degrees from it."""
    parts = []
    for meth in sorted({r["method"] for r in rows} - {"freq"}):
        far = [r["round_trip"] for r in rows if r["method"] == meth and 20 <= 180 - r["angle"] <= 160
               and r["angle"] % 90 != 0]
        near = [(r["round_trip"], r["angle"]) for r in rows if r["method"] == meth and 0 < 180 - r["angle"] < 20]
        if far and near:
            e, a = max(near)
            parts.append(f"{meth} {e / max(far):.1f}x (at {a:g})")
    if not parts:
        return ""
    return ("For comparison, the spatial kernels (direct interpolation, no shears) have round-trip errors near 180 "
            "degrees of up to " + ", ".join(parts) + " their worst elsewhere: near 180 the fractional offsets of "
            "the output samples vary slowly, so large regions sit near the worst offset (half a sample).")


def write_markdown(results, path, out_dir):
    m = results["measurements"]
    zones = {z["id"]: z for z in results["zones"]}
    rel = os.path.relpath(out_dir, os.path.dirname(os.path.abspath(path)))
    L = ["# fovea stability map", ""]
    L.append(f"Generated by `tests/bench/stability_bench.py`{' --smoke' if results['smoke'] else ''} on "
             f"{results['date']} from `{os.path.relpath(os.path.join(out_dir, 'stability.json'), os.path.dirname(os.path.abspath(path)))}`"
             f" (issue 9). Every input is an analytic function generated by the script; every tool ran with "
             f"`--threads {THREADS}`; every error is against the analytic truth, evaluated in float64 at the positions "
             "the output's header gives. Accuracy only: nothing here is timed. Machine: "
             f"{results['machine'].get('cpu_model', '?')}; tools: {results['versions'].get('resample-iso', '?')}.")
    L.append("")
    if results["smoke"]:
        L += ["**Smoke run: tiny sizes, few points. The thresholds below are NOT the map; see docs/stability.md.**", ""]
    L += ["## Zones (where the tools should warn)", "",
          "Each threshold is computed by the script from the measurements below with the stated rule; `-` = no zone in "
          "the measured range (no warning needed).", "",
          "| id | tool | condition | threshold | criterion | warning |", "|---|---|---|---|---|---|"]
    for z in results["zones"]:
        thr = fmt(z["threshold"], "g")
        if z.get("by_interp"):
            thr += " (" + ", ".join(f"{k} {fmt(v, 'g')}" for k, v in z["by_interp"].items()) + ")"
        L.append(f"| `{z['id']}` | {z['tool']} | {z['condition']} | {thr} | {z['criterion']} | {z['warning'] or '-'} |")
    L.append("")
    alts = [z for z in results["zones"] if z.get("alternative")]
    if alts:
        L += ["Alternative rules, computed the same way for comparison (not used for the thresholds above):", ""]
        for z in alts:
            a = z["alternative"]
            val = fmt(a.get("threshold"), "g") if "threshold" in a else ", ".join(
                f"{k} {fmt(v, 'g')}" for k, v in a["by_interp"].items())
            L.append(f"- `{z['id']}`: {a['criterion']} -> {val}")
        L.append("")
    L += ["The evidence behind each threshold (the numbers the rule was applied to):", ""]
    for z in results["zones"]:
        L.append(f"- `{z['id']}`: {z['evidence']}")
    L.append("")

    # 1 Gibbs
    g = m["gibbs"]
    L += ["## 1. Gibbs ringing at step edges, with and without windows", "", g["description"], "",
          "| magnification | method | overshoot % | undershoot % | ripple extent (samples) | 10-90 % rise (samples) |",
          "|---|---|---|---|---|---|"]
    for r in g["rows"]:
        L.append(f"| x{r['factor']:g} | {r['label']} | {r['overshoot_pct']:.2f} | {r['undershoot_pct']:.2f} | "
                 f"{r['ripple_extent_samples']:.1f} | {fmt(r['rise_10_90_samples'], '.2f')} |")
    L.append("")
    fmax = max(g["rows"], key=lambda r: r["overshoot_pct"] if r["method"] == "freq-none" else -1)
    best_w = min((r for r in g["rows"] if r["method"].startswith("freq-") and r["method"] != "freq-none"
                  and r["factor"] == fmax["factor"]), key=lambda r: r["overshoot_pct"])
    worst_sp = max((r for r in g["rows"] if r["method"] in SPATIAL), key=lambda r: r["overshoot_pct"])
    L.append(f"**Where it fails:** unwindowed freq (`--window none`) overshoots a sharp step by up to "
             f"{fmax['overshoot_pct']:.1f} % (at x{fmax['factor']:g}) with ripples out to "
             f"{fmax['ripple_extent_samples']:.0f} input samples; `{best_w['label']}` cuts that to "
             f"{best_w['overshoot_pct']:.2f} % at the price of a {fmt(best_w['rise_10_90_samples'], '.2f')}-sample rise "
             f"(vs {fmt(fmax['rise_10_90_samples'], '.2f')}). The worst spatial kernel, {worst_sp['method']}, overshoots "
             f"{worst_sp['overshoot_pct']:.1f} % (x{worst_sp['factor']:g}). `--window auto` is none below x2 and welch "
             "from x2; `--clamp` removes over- and undershoot beyond the input's range.")
    L += ["", f"![ringing]({rel}/stability_ringing.png)", ""]

    # 2 wrap
    w = m["wraparound"]
    z = zones["resample.periodic_jump"]
    L += ["## 2. Wrap-around with --boundary periodic", "", w["description"], ""]
    for s in w["sizes"]:
        L += [f"n = {s['length']} ({s['beams']} beams):", "",
              "| jump J | tool's J | periodic edges | periodic interior | mirror edges | mirror interior | bridge edges | "
              "window edges | periodic max edge error (steps) |", "|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(s["rows"], key=lambda r: r["jump"]):
            b = r["boundaries"]
            L.append(f"| {r['jump']:.3g} | {fmt(b['periodic'].get('tool_end_to_end_jump'), '.3g')} | "
                     f"{b['periodic']['edge_rel_rms']:.2e} | {b['periodic']['interior_rel_rms']:.2e} | "
                     f"{b['mirror']['edge_rel_rms']:.2e} | {b['mirror']['interior_rel_rms']:.2e} | "
                     f"{b['bridge']['edge_rel_rms']:.2e} | {b['window']['edge_rel_rms']:.2e} | "
                     f"{b['periodic']['max_abs_edge_in_steps']:.2g} |")
        L.append("")
    big = max((r for s in w["sizes"] for r in s["rows"]), key=lambda r: r["jump"])
    L.append(f"**Where it fails:** periodic's edge error grows with the jump while mirror's does not; from J = "
             f"{fmt(z['threshold'], 'g')} on it is above {WRAP_ABSOLUTE:g} of the signal's RMS (and more than {WRAP_RATIO:g}x "
             f"mirror's from J = {fmt(z['alternative']['threshold'], 'g')} on; at J = {big['jump']:.3g}: periodic "
             f"{big['boundaries']['periodic']['edge_rel_rms']:.2e} vs mirror {big['boundaries']['mirror']['edge_rel_rms']:.2e}"
             f" of the base signal's RMS at the edges, {big['boundaries']['periodic']['interior_rel_rms']:.2e} vs "
             f"{big['boundaries']['mirror']['interior_rel_rms']:.2e} in the interior). resample-iso warns from this threshold on "
             "(tools/common/stability_zones.hpp, checked against this JSON by a test). "
             + (lambda lo, hi: f"--boundary bridge stays near mirror ({lo['boundaries']['bridge']['edge_rel_rms']:.2e} "
                f"at J = {lo['jump']:.2g}, {hi['boundaries']['bridge']['edge_rel_rms']:.2e} at J = {hi['jump']:.3g}); "
                f"--boundary window has the largest edge error of all four at every jump "
                f"({lo['boundaries']['window']['edge_rel_rms']:.2e} at J = {lo['jump']:.2g}, "
                f"{hi['boundaries']['window']['edge_rel_rms']:.2e} at J = {hi['jump']:.3g}) with a small interior "
                f"error ({lo['boundaries']['window']['interior_rel_rms']:.1e}): its taper (Tukey over 10 % of the axis at "
                "each end, libresample tukey_taper) makes the tapered beam steep near the ends, and the compensation "
                "(division by the interpolated taper) amplifies the error there."
                if all(lo["boundaries"]["window"]["edge_rel_rms"] >= lo["boundaries"][b]["edge_rel_rms"]
                       for b in ("periodic", "mirror", "bridge")) else
                f"--boundary bridge: {lo['boundaries']['bridge']['edge_rel_rms']:.2e} at J = {lo['jump']:.2g}, "
                f"{hi['boundaries']['bridge']['edge_rel_rms']:.2e} at J = {hi['jump']:.3g}; --boundary window: "
                f"{lo['boundaries']['window']['edge_rel_rms']:.2e} and {hi['boundaries']['window']['edge_rel_rms']:.2e}.")(
                 min(w["sizes"][-1]["rows"], key=lambda r: r["jump"]), max(w["sizes"][-1]["rows"], key=lambda r: r["jump"])))
    L += ["", f"![wraparound]({rel}/stability_wraparound.png)", ""]

    # 3 fvr
    f = m["fvr"]
    L += ["## 3. FVR aliasing and dishing vs padding and kernel", "", f["description"], ""]
    for s in f["sizes"]:
        L += [f"{s['n']}^3, detector {s['detector']}^2:", "",
              "| interp | pad | error (1,0,0) | error (1,2,3) | mean | dishing | aliasing | aliasing --keep-outside |",
              "|---|---|---|---|---|---|---|---|"]
        for r in s["rows"]:
            L.append(f"| {r['interp']} | {fmt(r['pad'], 'g')} | {r['views']['x']['rel_rms']:.4f} | "
                     f"{r['views']['oblique']['rel_rms']:.4f} | {r['rel_rms_mean']:.4f} | {r['dishing']:.4f} | "
                     f"{r['aliasing']:.2e} | {fmt(r.get('aliasing_keep_outside'), '.2e')} |")
        L.append("")
    zl, za = zones.get("fvr.linear_low_pad"), zones["fvr.low_pad"]
    s = f["sizes"][-1]

    def err(i, p):
        return next((r["rel_rms_mean"] for r in s["rows"] if r["interp"] == i and r["pad"] == p), None)

    ray = next(r for r in s["rows"] if r["interp"] == "raysum")
    pads = sorted({r["pad"] for r in s["rows"] if r["pad"] is not None})
    L.append(f"**Where it fails ({s['n']}^3):** linear at pad {pads[0]:g} has {fmt(err('linear', pads[0]), '.3f')} "
             f"relative error vs {fmt(err('linear', pads[-1]), '.3f')} at pad {pads[-1]:g}; the linear zone is pad < "
             f"{fmt(zl['threshold'] if zl else None, 'g')}. Per interpolation the pad limits are "
             + ", ".join(f"{k} {fmt(v, 'g')}" for k, v in za["by_interp"].items())
             + f" (rule: over {FVR_DEFAULT_RATIO:g}x the error of the defaults, {fmt(err(*FVR_DEFAULT), '.3f')} here). "
               f"Dishing at pad {pads[0]:g}: " + ", ".join(
                   f"{i} {next(r['dishing'] for r in s['rows'] if r['interp'] == i and r['pad'] == pads[0]):.3f}"
                   for i in ("linear", "cubic", "bspline3")) + f" (outer/exact; {pads[-1]:g}: "
             + ", ".join(f"{i} {next(r['dishing'] for r in s['rows'] if r['interp'] == i and r['pad'] == pads[-1]):.3f}"
                         for i in ("linear", "cubic", "bspline3"))
             + "); aliasing energy with --keep-outside at pad " + f"{pads[0]:g}: " + ", ".join(
                 f"{i} {next(r['aliasing_keep_outside'] for r in s['rows'] if r['interp'] == i and r['pad'] == pads[0]):.1e}"
                 for i in ("linear", "cubic", "bspline3")) + f" (pad {pads[-1]:g}: " + ", ".join(
                 f"{i} {next(r['aliasing_keep_outside'] for r in s['rows'] if r['interp'] == i and r['pad'] == pads[-1]):.1e}"
                 for i in ("linear", "cubic", "bspline3"))
             + f"). raysum (spatial line integrals through the same voxels, no Fourier interpolation) gives "
               f"{ray['rel_rms_mean']:.3f}: roughly the part of every method's error that comes from the voxelised "
               "phantom (box-averaged, not band-limited) against the continuous exact projection.")
    L += ["", f"![fvr]({rel}/stability_fvr.png)", ""]

    # 4 chirpz
    c = m["chirpz"]
    zc = zones["resample.chirpz_length"]
    L += ["## 4. chirp-z precision vs length", "", c["description"], "",
          "| length | chirp-z x2 | chirp-z x3.2 | FFTW x2 | chirp-z vs FFTW x2 (periodic) | chirp-z vs FFTW x2 (mirror) | "
          "chirp-z transform length x3.2 | input rounding |", "|---|---|---|---|---|---|---|---|"]
    for r in c["rows"]:
        R = r["runs"]
        L.append(f"| {r['length']} | {R['chirpz-x2-periodic']['rel_rms_vs_truth']:.2e} | "
                 f"{R['chirpz-x3.2-periodic']['rel_rms_vs_truth']:.2e} | {R['fftw-x2-periodic']['rel_rms_vs_truth']:.2e} | "
                 f"{r['chirpz_vs_fftw_x2_periodic']:.2e} | {r['chirpz_vs_fftw_x2_mirror']:.2e} | "
                 f"{R['chirpz-x3.2-periodic']['transform_length']} | {r['input_rounding_rel_rms']:.1e} |")
    L.append("")
    worst = max(c["rows"], key=lambda r: r["runs"]["chirpz-x3.2-periodic"]["rel_rms_vs_truth"])
    L.append(f"**Where it fails:** " + (
        f"from length {zc['threshold']} on chirp-z's error exceeds {CHIRPZ_LIMIT:g}." if zc["threshold"] is not None else
        f"nowhere in lengths {c['rows'][0]['length']}-{c['rows'][-1]['length']}: chirp-z's error stays below "
        f"{CHIRPZ_LIMIT:g} (worst {worst['runs']['chirpz-x3.2-periodic']['rel_rms_vs_truth']:.2e} at "
        f"{worst['length']}, x3.2), so the zone has no threshold."))
    L += ["", f"![chirpz]({rel}/stability_chirpz.png)", ""]

    # 5 rotation
    ro = m["rotation"]
    zr = zones["rotate.near_180"]
    L += ["## 5. Shear factorization near 180 degrees", "", ro["description"], "",
          f"About z, {ro['planes']['n']}^2:", "", "| method | angle | single | round trip | max shear | 90-degree split |",
          "|---|---|---|---|---|---|"]
    for r in ro["planes"]["rows"]:
        L.append(f"| {r['method']} | {r['angle']:g} | {r['single']:.2e} | {r['round_trip']:.2e} | "
                 f"{fmt(r['max_shear'], '.3g')} | {r['ninety_degree_split'] or '-'} |")
    L.append("")
    if ro.get("oblique"):
        L += [f"About (1,2,3), {ro['oblique']['n']}^3, freq:", "", "| angle | single | round trip | max shear |",
              "|---|---|---|---|"]
        for r in ro["oblique"]["rows"]:
            L.append(f"| {r['angle']:g} | {r['single']:.2e} | {r['round_trip']:.2e} | {fmt(r['max_shear'], '.3g')} |")
        L.append("")
    L.append("**Where it fails:** " + (f"within {zr['threshold']:g} degrees of 180 freq's error rises above "
                                       f"{ROTATE_RATIO:g}x its level elsewhere." if zr["threshold"] else
                                       "nowhere near 180 degrees: splitting off exact 90-degree rotations keeps the "
                                       "residual shear small, and freq's error near 180 stays at or below its level at "
                                       "other angles, so the zone has no threshold.") + " " + zr["evidence"] + ". "
             + spatial_near_180(ro["planes"]["rows"]))
    L += ["", f"![rotation]({rel}/stability_rotation.png)", ""]

    # 6 extremes
    e = m["extreme_ratio"]
    ze = zones["resample.extreme_ratio"]
    L += ["## 6a. Extreme ratios", "", e["description"], ""]
    facs = sorted({r["factor"] for r in e["rows"]})
    L += ["| method | " + " | ".join(f"x{x:g}" for x in facs) + " |", "|---|" + "---|" * len(facs)]
    for mid, _ in EXTREME_METHODS:
        L.append(f"| {mid} | " + " | ".join(
            f"{next(r['rel_rms'] for r in e['rows'] if r['method'] == mid and r['factor'] == x):.2e}" for x in facs) + " |")
    L.append("")
    fq = [r["rel_rms"] for r in e["rows"] if r["method"] == "freq-periodic"]
    L.append(f"**Where it fails:** freq with a periodic boundary stays at {min(fq):.1e}-{max(fq):.1e} from x{facs[0]:g} to "
             f"x{facs[-1]:g} (no degradation at extreme ratios); with the default mirror boundary on these periodic beams "
             "the error is the boundary's, not the ratio's. The spatial kernels do not low-pass when minifying: "
             + (f"at or below x{ze['threshold']:g} content above the new Nyquist frequency aliases in ({ze['evidence']})."
                if ze["threshold"] else "no measured factor showed aliasing above the criterion.")
             + " Magnifying, they keep their own interpolation error at any ratio. "
             + (lambda d: f"The default `--window auto` (welch from x2 on) costs {d:.2g} relative RMS on these beams "
                          "(content up to 0.43 cycles/sample) at every magnification from x2: the window attenuates "
                          "content near the input's Nyquist frequency by design (against ringing, section 1)."
                if d is not None else "")(next((r["rel_rms"] for r in e["rows"] if r["method"] == "freq-default"
                                                and r["factor"] == max(facs)), None)))
    L += ["", f"![extreme]({rel}/stability_extreme.png)", ""]

    sa = m["short_axis"]
    zs = zones["resample.short_axis"]
    L += ["## 6b. Axes of 1, 2, 3 (and more) samples", "", sa["description"], "",
          "| n | method | exit | output length | overshoot of range | max in-hull error of range | values (n <= 4) |",
          "|---|---|---|---|---|---|---|"]
    for r in sa["rows"]:
        if r["rc"] != 0:
            L.append(f"| {r['length']} | {r['method']} | {r['rc']} | - | - | - | {r.get('stderr', '')} |")
            continue
        vals = ", ".join(f"{v:.3g}" for v in r["values"]) if r["values"] else ""
        L.append(f"| {r['length']} | {r['method']} | 0 | {r['output_length']} | {100 * r['overshoot_of_range']:.2f} % | "
                 f"{fmt(100 * r['max_error_in_hull_of_range'] if r['max_error_in_hull_of_range'] is not None else None, '.2f')}"
                 f" % | {vals} |")
    L.append("")
    L.append("**Where it fails:** " + (f"freq on an axis of fewer than {zs['threshold']} samples over/undershoots the "
                                       f"input's range by more than {100 * SHORT_AXIS_OVERSHOOT:g} % ({zs['evidence']})."
                                       if zs["threshold"] else f"freq stays within {100 * SHORT_AXIS_OVERSHOOT:g} % of the "
                                       f"input's range on every measured length ({zs['evidence']})."))
    L.append("")

    it = m["int16"]
    L += ["## 6c. int16 clamping", "", it["description"], "",
          "| step height | method | float max | samples beyond int16 (float run) | clamped (int16 run's warning) | "
          "max int16 - round(float) |", "|---|---|---|---|---|---|"]
    for r in it["rows"]:
        L.append(f"| {r['step_height']} | {r['method']} | {r['float_max']:.1f} | {r['float_samples_outside_int16']} of "
                 f"{r['samples']} | {fmt(r['reported_clamped'], 'd') if r['reported_clamped'] is not None else 'no warning'}"
                 f" | {r['max_abs_int_vs_rounded_float']:g} |")
    L.append("")
    agree = all((r["reported_clamped"] or 0) == r["float_samples_outside_int16"] for r in it["rows"])
    L.append("**Where it fails:** any step whose overshoot crosses 32767 clamps; the int16 run's warning count "
             + ("equals the float run's count of samples beyond the int16 range in every case" if agree else
                "**differs** from the float run's count in some rows (see the table)")
             + ", and the int16 output " + ("equals" if all(r["max_abs_int_vs_rounded_float"] <= 1 for r in it["rows"])
                                            else "**does not equal**") + " the float output rounded and clamped (to 1).")
    L.append("")
    gr = m["gradient"]
    L += ["## 7. Gradient estimators from smooth to near Nyquist", "", gr["description"], ""]
    fractions = sorted({r["nyquist_fraction"] for r in gr["rows"]})
    for where, title in (("voxels", "at the voxels"), ("between", "between the voxels")):
        L += [f"Relative RMS error {title} (rows: w / pi):", "",
              "| w / pi | " + " | ".join(e for e, _ in GRADIENT_ESTIMATORS) + " |",
              "|---|" + "---|" * len(GRADIENT_ESTIMATORS)]
        for f in fractions:
            cells = [next(r["rel_rms"] for r in gr["rows"] if r["where"] == where and r["estimator"] == e
                          and r["nyquist_fraction"] == f) for e, _ in GRADIENT_ESTIMATORS]
            L.append(f"| {f:.3f} | " + " | ".join(fmt(c, ".2g") for c in cells) + " |")
        L.append("")
    parts = []
    for width in (4, 6, 10):
        eid = f"ideal-trunc w={width}"
        on, off = gradient_losing_band(gr["rows"], eid, "voxels"), gradient_losing_band(gr["rows"], eid, "between")
        parts.append(f"{eid} loses to central at w / pi = " + (", ".join(f"{f:.2f}" for f in on) or "none")
                     + " at the voxels and " + (", ".join(f"{f:.2f}" for f in off) or "none") + " between them")
    low = min(fractions)

    def at(e, where):
        return next(r["rel_rms"] for r in gr["rows"] if r["where"] == where and r["estimator"] == e
                    and r["nyquist_fraction"] == low)
    ratios = ", ".join(f"w={w} {at(f'ideal-trunc w={w}', 'voxels') / at('central', 'voxels'):.1f}x" for w in (4, 6, 10))
    L.append("**Where it fails:** the truncated ideal derivative (`ideal-trunc`) is the sawtooth's Fourier series cut "
             "at width/2 terms; its response is w - m3 w^3 / 6 + ... with m3 = -2, 3, 5 for widths 4, 6, 10 against "
             "central differences' 1 (docs/methods.md 4.6), so on smooth, curved content it is biased and **less "
             f"accurate than central differences**: at w / pi = {low:.3f} its error is {ratios} central's at the voxels. "
             + "; ".join(parts) + ". It wins near Nyquist, where central differences' sin(w) falls away. It is exact "
             "on ramps and quadratics (as are central and goss; docs/methods.md 4.6). Goss's window removes most of "
             "the bias. At the voxels cubic-deriv is central differences (the Keys cubic's derivative at the "
             "integers is [1/2, 0, -1/2]); only spectral is exact there, and between the voxels it inherits "
             "trilinear interpolation's error.")
    L.append("")
    L += ["## Runs", "", f"{results['runs']} tool runs in {results['seconds']:.0f} s. Versions: "
          + ", ".join(f"{k} {v}" for k, v in results["versions"].items()) + ".", ""]
    if results.get("failures"):
        L += ["Failures:", ""] + [f"- {x}" for x in results["failures"]] + [""]
    with open(path, "w") as fh:
        fh.write("\n".join(L).rstrip() + "\n")


# ---------------------------------------------------------------------------------------------------


TOOLS = ("resample-iso", "fvr-project", "rotate-scaled", "fovea-phantom", "gradient-shade")


def versions(run):
    import matplotlib
    import nrrd

    v = {}
    for tool in TOOLS:
        proc = subprocess.run([run.tool(tool), "--version"], capture_output=True, text=True)
        v[tool] = (proc.stdout.strip() or proc.stderr.strip()).splitlines()[0]
    built = [os.path.getmtime(run.tool(t)) for t in TOOLS]
    v["tools_built"] = datetime.datetime.fromtimestamp(max(built), datetime.timezone.utc).isoformat(timespec="seconds")
    cache = os.path.join(os.path.dirname(os.path.abspath(run.bin)), "CMakeCache.txt")
    if os.path.exists(cache):
        for line in open(cache):
            if line.startswith("CMAKE_BUILD_TYPE:"):
                v["build type"] = line.strip().partition("=")[2]
    v.update({"numpy": np.__version__, "matplotlib": matplotlib.__version__, "pynrrd": getattr(nrrd, "__version__", "?")})
    return v


def config(smoke):
    if smoke:
        return {"gibbs_length": 32, "gibbs_factors": [2.0], "wrap_lengths": [32], "wrap_beams": 4, "wrap_factor": 2.0,
                "wrap_ramps": [0.0, 2.0, 8.0, 32.0], "fvr_sizes": [24], "fvr_interps": ["linear", "cubic", "bspline3"],
                "fvr_pads": [0.0, 0.2, 0.5, 1.0], "chirpz_lengths": [8, 64, 512], "chirpz_beams": 2, "rot_size": 24,
                "rot_methods": ["freq", "linear"], "rot_angles": [45.0, 150.0, 179.0, 180.0], "rot3_size": 0,
                "rot3_angles": [], "extreme_length": 100, "extreme_beams": 2, "extreme_factors": [0.1, 0.5, 20.0],
                "short_lengths": [1, 2, 3], "int16_heights": [30000, 32767], "gradient_length": 40,
                "gradient_fractions": [0.1, 0.5, 0.9], "gradient_spacing": 0.7}
    return {"gibbs_length": 64, "gibbs_factors": [1.5, 2.0, 3.2, 4.0], "wrap_lengths": [64, 128], "wrap_beams": 16,
            "wrap_factor": 2.0, "wrap_ramps": [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0,
                                               48.0, 64.0],
            "fvr_sizes": [64, 96, 128], "fvr_interps": ["linear", "cubic", "bspline3"], "fvr_pads": [0.0, 0.1, 0.2, 0.5, 1.0],
            "chirpz_lengths": [8, 12, 16, 24, 32, 48, 64, 100, 128, 256, 500, 512, 1000, 1024, 2048, 3000, 4096, 8192,
                               16384, 32768, 65536, 262144, 1048576], "chirpz_beams": 4,
            "rot_size": 64, "rot_methods": ["freq", "bspline3", "cubic", "linear"],
            "rot_angles": [30.0, 45.0, 90.0, 135.0, 150.0, 170.0, 175.0, 178.0, 179.0, 179.5, 180.0],
            "rot3_size": 40, "rot3_angles": [45.0, 150.0, 170.0, 178.0, 179.5, 180.0],
            "extreme_length": 200, "extreme_beams": 4, "extreme_factors": [0.1, 0.2, 0.3, 0.5, 0.75, 0.9, 2.0, 5.0, 20.0],
            "short_lengths": [1, 2, 3, 4, 5, 6, 8, 12, 16], "int16_heights": [16000, 29000, 30000, 31000, 32000, 32767],
            "gradient_length": 97, "gradient_fractions": [0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9],
            "gradient_spacing": 0.7}


MODES = [("gibbs", mode_gibbs), ("wraparound", mode_wraparound), ("fvr", mode_fvr), ("chirpz", mode_chirpz),
         ("rotation", mode_rotation), ("extreme_ratio", mode_extreme_ratio), ("short_axis", mode_short_axis),
         ("int16", mode_int16), ("gradient", mode_gradient)]


def publish(results, out_dir, markdown):
    results["zones"] = derive_zones(results["measurements"])
    results["charts"] = charts(results, out_dir)
    tmp = os.path.join(out_dir, "stability.json.tmp")
    with open(tmp, "w") as f:
        json.dump(results, f, indent=1)
    os.replace(tmp, os.path.join(out_dir, "stability.json"))
    write_markdown(results, markdown, out_dir)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    parser.add_argument("--bin", help="folder with the fovea tools [default: ROOT/build/release/bin]")
    parser.add_argument("--out", help="results folder [default: ROOT/docs/benchmarks; smoke: ROOT/build/bench-smoke]")
    parser.add_argument("--markdown", help="markdown file [default: ROOT/docs/stability.md; smoke: OUT/stability.md]")
    parser.add_argument("--work", help="scratch folder [default: ROOT/build/stability-work; smoke: OUT/stability-work]")
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, few points (< 60 s); writes only under "
                                                             "build/bench-smoke unless --out/--markdown say otherwise")
    parser.add_argument("--modes", help="comma-separated subset of " + ",".join(k for k, _ in MODES) + " (for "
                                        "development; zones need all)")
    parser.add_argument("--from-json", metavar="JSON", help="only re-derive the zones, redraw the charts and rewrite "
                                                            "the markdown from a stability JSON")
    args = parser.parse_args()
    args.bin = os.path.abspath(args.bin or os.path.join(root, "build", "release", "bin"))
    args.out = os.path.abspath(args.out or (os.path.join(root, "build", "bench-smoke") if args.smoke
                                           else os.path.join(root, "docs", "benchmarks")))
    args.markdown = os.path.abspath(args.markdown or (os.path.join(args.out, "stability.md") if args.smoke
                                                      else os.path.join(root, "docs", "stability.md")))
    args.work = os.path.abspath(args.work or (os.path.join(args.out, "stability-work") if args.smoke
                                              else os.path.join(root, "build", "stability-work")))
    os.makedirs(args.out, exist_ok=True)
    if args.from_json:
        with open(args.from_json) as f:
            results = json.load(f)
        publish(results, args.out, args.markdown)
        log(f"re-derived zones, charts and {args.markdown} from {args.from_json}")
        return 0
    for tool in TOOLS:
        if not os.access(os.path.join(args.bin, tool), os.X_OK):
            print(f"stability: {os.path.join(args.bin, tool)} not found; build fovea first (cmake --build "
                  "build/release) or pass --bin DIR", file=sys.stderr)
            return 2
    os.makedirs(args.work, exist_ok=True)
    run = Runner(args)
    cfg = config(args.smoke)
    wanted = [k for k, _ in MODES] if not args.modes else [s.strip() for s in args.modes.split(",")]
    t0 = time.perf_counter()
    results = {"schema": SCHEMA, "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               "smoke": bool(args.smoke), "machine": benchlib.machine_info(), "versions": versions(run),
               "settings": {"threads": THREADS, "seed": SEED, "config": cfg,
                            "criteria": {"wrap_ratio": WRAP_RATIO, "wrap_absolute": WRAP_ABSOLUTE,
                                         "fvr_default_ratio": FVR_DEFAULT_RATIO, "fvr_pad_ratio": FVR_PAD_RATIO,
                                         "chirpz_limit": CHIRPZ_LIMIT, "rotate_ratio": ROTATE_RATIO,
                                         "short_axis_overshoot": SHORT_AXIS_OVERSHOOT,
                                         "extreme_ratio": EXTREME_RATIO, "extreme_floor": EXTREME_FLOOR}},
               "measurements": {}}
    for key, fn in MODES:
        if key not in wanted:
            continue
        log(f"{key} ...")
        t1 = time.perf_counter()
        results["measurements"][key] = fn(run, cfg)
        results["measurements"][key]["seconds"] = time.perf_counter() - t1
    results["runs"] = run.runs
    results["seconds"] = time.perf_counter() - t0
    results["failures"] = run.failures
    if args.modes:
        with open(os.path.join(args.work, "partial.json"), "w") as f:
            json.dump(results, f, indent=1)
        log(f"partial run: {os.path.join(args.work, 'partial.json')} (no zones, charts or markdown)")
        return 0
    publish(results, args.out, args.markdown)
    log(f"wrote {os.path.join(args.out, 'stability.json')}, {len(results['charts'])} charts and {args.markdown} "
        f"({run.runs} tool runs, {results['seconds']:.0f} s)")
    return 1 if run.failures else 0


if __name__ == "__main__":
    sys.exit(main())
