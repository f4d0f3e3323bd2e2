# SPDX-License-Identifier: GPL-3.0-or-later
"""What the Python format checks of tests/cli share: ok/FAIL lines, the failure count, running a tool, and
fovea's geometry as an affine."""
import os
import subprocess
import sys

import numpy as np

BIN, DATA, WORK = sys.argv[1:4]
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def run(*args):
    """A fovea tool of BIN with its arguments; stdout and stderr captured as text."""
    return subprocess.run([os.path.join(BIN, args[0]), *args[1:]], capture_output=True, text=True)


def lps_affine(info):
    """volume-info --json -> the 3x4 index -> LPS mm affine."""
    a = np.zeros((3, 4))
    a[:, :3] = np.asarray(info["direction"], float) * np.asarray(info["spacing"], float)[None, :]
    a[:, 3] = info["origin"]
    return a


def rotation(axis, degrees):
    """The 3x3 rotation by `degrees` counter-clockwise about `axis` (Rodrigues)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.radians(degrees)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def finish():
    print(f"{len(failures)} failures")
    sys.exit(1 if failures else 0)
