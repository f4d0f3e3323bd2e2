# SPDX-License-Identifier: GPL-3.0-or-later
"""wavelet-preview's coarse levels against what they must be mathematically, with fvr-project's image as the
independent full-resolution reference (issue 21).

usage: wavelet_levels.py BIN DATA_DIR WORK

Level j of M is the projection shown at full resolution from C^j alone (docs/methods.md 4.5), i.e. an element of
the scaling space V_j:
- haar: V_j holds images constant on 2^j x 2^j blocks, and the orthogonal projection onto it is the block mean.
  So L_j must be constant on blocks (at some alignment of the slice grid) and each whole block inside the
  detector must hold the mean of fvr-project's image over that block.
- bspline2: the synthesis scaling function is the linear B-spline, so V_j holds images bilinear between nodes
  2^j apart: along every row and column the second difference vanishes except at the nodes.
- Both: each coarser level is farther from the full image (less detail), and the full image is fvr-project's.
--keep-outside on both tools, so no pixel is zeroed after the wavelet reconstruction. Tolerances: float FFT
rounding of the 2-D transforms (~1e-6 of the image's peak; 1e-5 asserted), and bspline2's truncated 41-tap duals
reconstruct to 3.3e-6 per level (docs/methods.md 4.5), which does not enter the V_j structure (that comes from
the synthesis filters alone).
"""
import os

import nrrd
import numpy as np

from format_checks import WORK, check, finish, run

os.makedirs(WORK, exist_ok=True)
# haar: 3 levels; bspline2's 41-tap duals need side / 2^(M-1) >= 41, 2 levels on this 96-pixel slice grid.
LEVELS = {"haar": 3, "bspline2": 2}
TOL = 1e-5


def image(path):
    a, _ = nrrd.read(path, index_order="C")
    return np.asarray(a, np.float64).reshape(a.shape[-2:])  # [y, x]


head = os.path.join(WORK, "head48.nrrd")
r = run("fovea-phantom", "head", "--size", "48", "-o", head)
check(r.returncode == 0, "fovea-phantom head --size 48")
view = ["--direction", "1,2,3", "--detector", "70,62", "--keep-outside", "--plan", "estimate", "--quiet"]
full = os.path.join(WORK, "fvr.nrrd")
r = run("fvr-project", head, "-o", full, *view)
check(r.returncode == 0, "fvr-project runs")
reference = image(full)
peak = float(np.max(np.abs(reference)))


def levels(wavelet):
    prefix = os.path.join(WORK, wavelet + ".nrrd")
    r = run("wavelet-preview", head, "-o", prefix, "--wavelet", wavelet, "--levels", str(LEVELS[wavelet]), *view)
    check(r.returncode == 0, f"wavelet-preview --wavelet {wavelet} runs" + (f": {r.stderr.strip()}" if r.returncode else ""))
    if r.returncode != 0:
        return None
    stack = [image(os.path.join(WORK, f"{wavelet}_L{j}.nrrd")) for j in range(LEVELS[wavelet] + 1)]
    err0 = float(np.max(np.abs(stack[0] - reference))) / peak
    check(err0 < TOL, f"{wavelet} L0 is fvr-project's image ({err0:.2g} of the peak)")
    return stack


def block_view(a, size, oy, ox):
    """Whole size x size blocks of a starting at (oy, ox): [by, bx, size, size]."""
    ny, nx = (a.shape[0] - oy) // size, (a.shape[1] - ox) // size
    b = a[oy:oy + ny * size, ox:ox + nx * size]
    return b.reshape(ny, size, nx, size).transpose(0, 2, 1, 3)


haar = levels("haar")
if haar:
    for j in range(1, LEVELS["haar"] + 1):
        size = 2 ** j
        # The alignment of the slice grid's blocks on the detector: the offsets with constant blocks.
        spread = {(oy, ox): float(np.max(np.ptp(block_view(haar[j], size, oy, ox), axis=(2, 3))))
                  for oy in range(size) for ox in range(size)}
        (oy, ox), flat = min(spread.items(), key=lambda kv: kv[1])
        check(flat / peak < TOL, f"haar L{j} is constant on {size}x{size} blocks (offset {oy},{ox}: spread "
              f"{flat / peak:.2g} of the peak)")
        means = block_view(reference, size, oy, ox).mean(axis=(2, 3))
        values = block_view(haar[j], size, oy, ox)[:, :, 0, 0]
        err = float(np.max(np.abs(values - means))) / peak
        check(err < TOL, f"haar L{j}'s blocks hold the block means of fvr-project's image ({err:.2g} of the peak)")

bspline = levels("bspline2")
if bspline:
    for j in range(1, LEVELS["bspline2"] + 1):
        size = 2 ** j
        for axis, name in ((1, "rows"), (0, "columns")):
            d2 = np.abs(np.diff(bspline[j], n=2, axis=axis)) / peak  # d2[k] is centred on pixel k + 1
            per_residue = [float(np.max(np.take(d2, np.arange(r, d2.shape[axis], size), axis=axis)))
                           for r in range(size)]
            nodes = int(np.argmax(per_residue))
            between = max(v for r, v in enumerate(per_residue) if r != nodes) if size > 1 else 0.0
            check(between < TOL and per_residue[nodes] > 100 * TOL,
                  f"bspline2 L{j} is linear between nodes {size} pixels apart along {name} (second difference "
                  f"{between:.2g} between, {per_residue[nodes]:.2g} at the nodes)")

for name, stack in (("haar", haar), ("bspline2", bspline)):
    if stack:
        distance = [float(np.sqrt(np.mean((stack[j] - reference) ** 2))) / peak for j in range(len(stack))]
        check(all(distance[j] < distance[j + 1] for j in range(len(stack) - 1)),
              f"{name}: each coarser level is farther from the full image (relative RMS "
              + ", ".join(f"L{j} {d:.2g}" for j, d in enumerate(distance)) + ")")

finish()
