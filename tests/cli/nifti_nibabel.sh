#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# NIfTI read and write against nibabel (issue 19): nibabel and pynrrd from PyPI in a virtual environment kept
# in the build folder; tests/cli/nifti_nibabel.py says what is checked.
# usage: nifti_nibabel.sh BIN DATA_DIR WORK VENV
set -euo pipefail
bin=$1 data=$2 work=$3 venv=$4
if ! "$venv/bin/python" -c 'import nibabel, nrrd, numpy' 2>/dev/null; then
  python3 -m venv "$venv" || { echo "FAIL: python3 -m venv failed (Debian: python3-venv)"; exit 1; }
  "$venv/bin/pip" install -q nibabel pynrrd numpy || { echo "FAIL: pip install nibabel pynrrd failed (PyPI unreachable?)"; exit 1; }
fi
rm -rf "$work"
exec "$venv/bin/python" "$(dirname "$0")/nifti_nibabel.py" "$bin" "$data" "$work"
