# SPDX-License-Identifier: GPL-3.0-or-later
"""gradient-shade's --gradient-out and --magnitude-out values against analytic gradients (issue 21).

usage: gradient_values.py BIN DATA_DIR WORK

Inputs are made here with numpy on an anisotropic (0.8, 1.1, 2.5 mm), oblique grid and written with pynrrd; the
truth is computed here in float64, never by the code under test. Gradients are physical vectors (LPS, per mm):
for an index-space gradient g the tool must write D diag(1/spacing) g (D orthonormal).

- A product of mirror-symmetric cosines cos(pi m i / (n - 1)) per axis (its own whole-sample mirror extension):
  spectral is exact at the voxels (float FFT rounding only), central differences give -sin(w) instead of -w
  per axis, exactly.
- A linear function of the physical position: every estimator that reproduces ramps returns its gradient at any
  position, on another grid (--spacing) and on an oblique reference grid (--like), away from the faces.
- --magnitude-out is the norm of --gradient-out.
"""
import os

import nrrd
import numpy as np

from format_checks import WORK, check, finish, rotation, run

os.makedirs(WORK, exist_ok=True)
SPACING = np.array([0.8, 1.1, 2.5])


DIRECTION = rotation([1, 2, 3], 25.0)  # columns: the index axes in LPS
ORIGIN = np.array([5.0, -3.0, 10.0])


def write(path, samples_zyx, direction=DIRECTION, spacing=SPACING, origin=ORIGIN):
    header = {"space": "left-posterior-superior", "space directions": (direction * spacing[None, :]).T.tolist(),
              "space origin": origin.tolist(), "kinds": ["domain"] * 3}
    nrrd.write(path, np.ascontiguousarray(samples_zyx, dtype=np.float32), header, index_order="C")


def index_grid(size):
    """Index arrays i, j, k of shape [z, y, x] for size (nx, ny, nz)."""
    k, j, i = np.meshgrid(*(np.arange(n, dtype=np.float64) for n in size[::-1]), indexing="ij")
    return i, j, k


def read_vectors(path):
    """([z, y, x, 3] float64 vectors, [z, y, x, 3] LPS positions of the voxels)."""
    a, h = nrrd.read(path, index_order="C")
    if a.ndim != 4 or a.shape[-1] != 3:
        raise RuntimeError(f"{path}: not a 3-component vector volume ({a.shape})")
    steps = np.array([d for d in h["space directions"] if d is not None and np.all(np.isfinite(d))], float)  # rows
    i, j, k = index_grid(a.shape[2::-1])
    positions = np.asarray(h["space origin"], float) + np.stack([i, j, k], axis=-1) @ steps
    return np.asarray(a, np.float64), positions


def read_scalars(path):
    a, _ = nrrd.read(path, index_order="C")
    return np.asarray(a, np.float64)


def physical(index_gradient):
    """[..., 3] per-index gradients -> per-mm LPS vectors: D diag(1/s) g."""
    return (index_gradient / SPACING) @ DIRECTION.T


def gradient_out(inp, name, *args):
    out = os.path.join(WORK, name)
    r = run("gradient-shade", inp, "--gradient-out", out, "--quiet", "--plan", "estimate", *args)
    check(r.returncode == 0, f"gradient-shade {' '.join(args)} runs" + (f": {r.stderr.strip()}" if r.returncode else ""))
    return read_vectors(out) if r.returncode == 0 else (None, None)


# --- cosines on the input grid -----------------------------------------------------------------------------
size = (25, 21, 17)
m = (3, 2, 1)
w = np.array([np.pi * mm / (n - 1) for mm, n in zip(m, size)])
i, j, k = index_grid(size)
c = [np.cos(w[0] * i), np.cos(w[1] * j), np.cos(w[2] * k)]
s = [np.sin(w[0] * i), np.sin(w[1] * j), np.sin(w[2] * k)]
cos_in = os.path.join(WORK, "cosines.nrrd")
write(cos_in, c[0] * c[1] * c[2])


def index_gradient(gain):
    """-gain[a] sin(w_a x_a) prod_{b != a} cos(w_b x_b) per axis a, [z, y, x, 3]."""
    return np.stack([-gain[0] * s[0] * c[1] * c[2], -gain[1] * c[0] * s[1] * c[2], -gain[2] * c[0] * c[1] * s[2]],
                    axis=-1)


truth = physical(index_gradient(w))
got, _ = gradient_out(cos_in, "cos-spectral.nrrd", "--estimator", "spectral")
if got is not None:
    # Float FFT round trip of a beam of 2n - 2 <= 48: eps (1 + 2 log2 48) = 7.3e-7 of sum |a_k| = 1, times
    # |w| <= pi per index unit, over the smallest spacing 0.8 mm: 2.9e-6 per component, 5e-6 for the vector.
    err = float(np.max(np.linalg.norm(got - truth, axis=-1)))
    check(err < 1e-5, f"spectral --gradient-out equals the analytic gradient per mm at every voxel ({err:.2g} < 1e-5)")
got, _ = gradient_out(cos_in, "cos-central.nrrd", "--estimator", "central")
if got is not None:
    # Float samples (ulp/2 = 6e-8) through [1/2, -1/2], over 0.8 mm: 1e-6.
    err = float(np.max(np.linalg.norm(got - physical(index_gradient(np.sin(w))), axis=-1)))
    check(err < 1e-6, f"central --gradient-out is -sin(w) per axis, per mm, at every voxel ({err:.2g} < 1e-6)")
    miss = float(np.max(np.linalg.norm(got - truth, axis=-1)))
    check(miss > 1e-3, f"central differences miss the true gradient visibly ({miss:.2g}): the check above can fail")

# --- a physical ramp on other grids ------------------------------------------------------------------------
size = (32, 28, 30)
g0 = np.array([0.6, -0.35, 0.2])  # per mm, LPS
i, j, k = index_grid(size)
positions = ORIGIN + np.stack([i, j, k], axis=-1) @ (DIRECTION * SPACING[None, :]).T
ramp_in = os.path.join(WORK, "ramp.nrrd")
write(ramp_in, 3.0 + positions @ g0)
inverse = np.linalg.inv(DIRECTION * SPACING[None, :])  # LPS offset -> index


def interior(pos, margin):
    """Output positions whose input index is at least `margin` from every face."""
    idx = (pos - ORIGIN) @ inverse.T
    return np.all((idx >= margin) & (idx <= np.array(size) - 1 - margin), axis=-1)


# An oblique reference grid of 16^3 about the ramp volume's centre.
like = os.path.join(WORK, "like.nrrd")
like_direction, like_spacing = rotation([-1, 0, 2], 40.0), np.array([1.3, 0.9, 1.7])
centre = ORIGIN + (DIRECTION * SPACING[None, :]) @ ((np.array(size) - 1) / 2.0)
write(like, np.zeros((16, 16, 16)), direction=like_direction, spacing=like_spacing,
      origin=centre - (like_direction * like_spacing[None, :]) @ np.full(3, 7.5))
# Float samples of |f| <= 60 carry 4e-6; filter gains sum |d| <= 4.4 (ideal-trunc width 10), over 0.8 mm: 2e-5.
# bspline3-deriv feels the mirrored faces through its prefilter, 0.268^10 x 60 = 1e-4, 10 voxels in.
for estimator, margin, tol in (("central", 6, 1e-4), ("intermediate", 6, 1e-4), ("cubic-deriv", 6, 1e-4),
                               ("bspline3-deriv", 10, 3e-4), ("ideal-trunc --width 10", 7, 1e-4), ("goss", 6, 1e-4)):
    for grid, args in (("--spacing 1.3", ["--spacing", "1.3"]), ("--like an oblique grid", ["--like", like])):
        got, pos = gradient_out(ramp_in, "ramp-grad.nrrd", "--estimator", *estimator.split(), *args)
        if got is None:
            continue
        keep = interior(pos, margin)
        err = float(np.max(np.linalg.norm(got[keep] - g0, axis=-1))) if keep.any() else float("inf")
        check(keep.sum() >= 50 and err < tol, f"{estimator} {grid}: the ramp's gradient per mm at {int(keep.sum())} "
              f"interior positions ({err:.2g} < {tol:g})")

# --- the magnitude is the norm of the vectors ----------------------------------------------------------------
mag = os.path.join(WORK, "cos-mag.nrrd")
vec = os.path.join(WORK, "cos-vec.nrrd")
r = run("gradient-shade", cos_in, "--gradient-out", vec, "--magnitude-out", mag, "--estimator", "cubic-deriv",
        "--spacing", "1.3", "--quiet")
check(r.returncode == 0, "gradient-shade --gradient-out and --magnitude-out together")
if r.returncode == 0:
    v, _ = read_vectors(vec)
    norm = np.linalg.norm(v, axis=-1)
    err = float(np.max(np.abs(read_scalars(mag) - norm)))
    check(err <= 1e-6 * max(1.0, float(norm.max())), f"--magnitude-out is the norm of --gradient-out ({err:.2g})")

finish()
