#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Runs one of the Python checks of tests/cli (NIfTI against nibabel, DICOM series against dcm2niix) in a
# virtual environment kept in the build folder, with the field's own readers from PyPI: nibabel, pynrrd,
# numpy, pydicom, dcm2niix (its PyPI wheel carries the binary) and SimpleITK.
# usage: python_check.sh VENV SCRIPT ARGS...
set -euo pipefail
venv=$1 script=$2
shift 2
if ! "$venv/bin/python" -c 'import nibabel, nrrd, numpy, pydicom, dcm2niix, SimpleITK' 2>/dev/null; then
  python3 -m venv "$venv" || { echo "FAIL: python3 -m venv failed (Debian: python3-venv)"; exit 1; }
  "$venv/bin/pip" install -q nibabel pynrrd numpy pydicom dcm2niix SimpleITK ||
    { echo "FAIL: pip install nibabel pynrrd numpy pydicom dcm2niix SimpleITK failed (PyPI unreachable?)"; exit 1; }
fi
exec "$venv/bin/python" "$(dirname "$0")/$script" "$@"
