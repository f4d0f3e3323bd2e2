# SPDX-License-Identifier: GPL-3.0-or-later
"""rotate-scaled's output values against the analytically moved object (issue 21).

usage: rotate_values.py BIN DATA_DIR WORK

The input is a sum of anisotropic Gaussians on an anisotropic oblique grid, made here with numpy and written with
pynrrd; they vanish (below 1e-9 of the peak) at the faces, so no boundary rule matters. The motion is a rotation
about an oblique axis (not a multiple of 90 degrees), a scaling and a translation; the tool's --help defines it:
input point p appears at centre + R S (p - centre) + translate. The truth at each output voxel q is therefore the
input function at S^-1 R^T (q - translate - centre) + centre, evaluated here in float64 at the positions the
output's header gives. The same for an ITK transform file (it maps output points to input points).

freq's bound: every 1-D pass is a scaled shift, exact for content below Nyquist; a shear by factor a turns a
frequency w along one axis into up to (1 + |a|) w along another, and the factors of a rotation by theta are at
most tan(theta/2) and sin(theta), so the intermediate volumes need the input band-limited to 1/(1 + sin theta) of
Nyquist. A Gaussian of width sigma voxels has relative spectrum exp(-(sigma w)^2 / 2) there: that tail, plus float
FFT rounding per pass (eps (1 + 2 log2 N) of the peak, four passes), is the derived bound. The spatial kernels
have no such bound; their errors are printed and must be larger than freq's.
"""
import math
import os

import nrrd
import numpy as np

from format_checks import WORK, check, finish, rotation, run

os.makedirs(WORK, exist_ok=True)
SIZE = (80, 72, 52)
SPACING = np.array([1.0, 1.1, 1.5])


DIRECTION = rotation([0, 1, 1], 12.0)
ORIGIN = np.array([-20.0, 15.0, 4.0])
AFFINE = DIRECTION * SPACING[None, :]  # index -> LPS offset
CENTRE_INDEX = (np.array(SIZE) - 1) / 2.0
CENTRE = ORIGIN + AFFINE @ CENTRE_INDEX
# (centre offset from the volume's centre in mm, sigmas in mm along LPS x, y, z, amplitude)
BLOBS = [((-3.0, 2.0, -1.5), (4.5, 5.0, 4.8), 100.0), ((3.0, -2.5, 2.0), (5.0, 4.5, 5.2), -40.0)]
SIGMA_VOXELS = min(min(s) for _, s, _ in BLOBS) / float(SPACING.max())


def blobs(points):
    """The input function at LPS points [..., 3], float64."""
    f = np.zeros(points.shape[:-1])
    for offset, sigma, amplitude in BLOBS:
        d = (points - CENTRE - np.asarray(offset)) / np.asarray(sigma)
        f += amplitude * np.exp(-0.5 * np.sum(d * d, axis=-1))
    return f


def voxel_points(size, affine, origin):
    k, j, i = np.meshgrid(*(np.arange(n, dtype=np.float64) for n in size[::-1]), indexing="ij")
    return origin + np.stack([i, j, k], axis=-1) @ affine.T


def read(path):
    a, h = nrrd.read(path, index_order="C")
    steps = np.asarray(h["space directions"], float)  # rows: the step of each index axis
    return np.asarray(a, np.float64), voxel_points(a.shape[::-1], steps.T, np.asarray(h["space origin"], float))


inp = os.path.join(WORK, "blobs.nrrd")
samples = blobs(voxel_points(SIZE, AFFINE, ORIGIN))
edges = np.concatenate([samples[[0, -1]].ravel(), samples[:, [0, -1]].ravel(), samples[:, :, [0, -1]].ravel()])
check(np.max(np.abs(edges)) < 1e-9 * 100.0, f"the input vanishes at the faces ({np.max(np.abs(edges)):.2g})")
nrrd.write(inp, samples.astype(np.float32), {"space": "left-posterior-superior", "space directions": AFFINE.T.tolist(),
                                            "space origin": ORIGIN.tolist(), "kinds": ["domain"] * 3}, index_order="C")

ANGLE, AXIS, SCALE, SHIFT = 37.0, (1.0, 2.0, 3.0), np.array([1.1, 0.9, 1.05]), np.array([2.0, -1.5, 3.0])
R = rotation(AXIS, ANGLE)
peak = float(np.max(np.abs(samples)))
longest = 2 * max(SIZE)
w = math.pi / (1.0 + math.sin(math.radians(ANGLE)))
tail = math.exp(-0.5 * (SIGMA_VOXELS * min(SCALE) * w) ** 2)
rounding = 4 * 6e-8 * (1 + 2 * math.log2(longest))
FREQ_BOUND = 2 * tail + rounding  # relative to the peak
print(f"freq bound {FREQ_BOUND:.2g} of the peak (spectral tail {tail:.2g}, rounding {rounding:.2g})")


def moved_truth(points):
    """Output positions -> the input function where they came from."""
    p = (points - SHIFT - CENTRE) @ R / SCALE + CENTRE  # S^-1 R^T (q - t - c) + c, row vectors
    return blobs(p)


def errors(out, truth_of):
    got, points = read(out)
    return float(np.max(np.abs(got - truth_of(points)))) / peak


motion = ["--axis", ",".join(f"{v:g}" for v in AXIS), "--angle", f"{ANGLE:g}", "--scale", ",".join(f"{v:g}" for v in SCALE),
          "--translate", ",".join(f"{v:g}" for v in SHIFT), "--center", ",".join(f"{v:.6f}" for v in CENTRE)]
results = {}
for method in ("freq", "bspline3", "cubic", "linear"):
    out = os.path.join(WORK, f"moved-{method}.nrrd")
    r = run("rotate-scaled", inp, "-o", out, "--method", method, "--quiet", "--plan", "estimate", *motion)
    check(r.returncode == 0, f"rotate-scaled --method {method} runs" + (f": {r.stderr.strip()}" if r.returncode else ""))
    if r.returncode == 0:
        results[method] = errors(out, moved_truth)
        print(f"     {method}: max error {results[method]:.3g} of the peak")
if "freq" in results:
    check(results["freq"] <= FREQ_BOUND, f"freq: the moved blobs to {results['freq']:.2g} of the peak (bound {FREQ_BOUND:.2g})")
    for method in ("bspline3", "cubic", "linear"):
        if method in results:
            check(results[method] > results["freq"], f"{method} ({results[method]:.2g}) is less accurate than freq")

# The same motion as an ITK transform file: it maps output points to input points, x -> A x + o with
# A = S^-1 R^T about the centre, so the truth is the input function at A (q - c) + c - S^-1 R^T t.
A = np.diag(1.0 / SCALE) @ R.T
offset = CENTRE - A @ CENTRE - A @ SHIFT
tfm = os.path.join(WORK, "motion.tfm")
with open(tfm, "w") as f:
    f.write("#Insight Transform File V1.0\n#Transform 0\nTransform: AffineTransform_double_3_3\nParameters: "
            + " ".join(f"{v:.17g}" for v in list(A.ravel()) + list(offset)) + "\nFixedParameters: 0 0 0\n")
out = os.path.join(WORK, "moved-tfm.nrrd")
r = run("rotate-scaled", inp, "-o", out, "--transform", tfm, "--method", "freq", "--quiet", "--plan", "estimate")
check(r.returncode == 0, "rotate-scaled --transform runs" + (f": {r.stderr.strip()}" if r.returncode else ""))
if r.returncode == 0:
    e = errors(out, lambda q: blobs(q @ A.T + offset))
    check(e <= FREQ_BOUND, f"freq with --transform: the moved blobs to {e:.2g} of the peak (bound {FREQ_BOUND:.2g})")

finish()
