#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# An input or output behind a folder the user may not enter is "cannot be reached: Permission denied", not "no
# such file" or "does not exist": the user has to fix a permission, not a path. Root enters every folder, so as
# root the tools run as an unused uid (setpriv), from copies in a folder under /tmp that the uid can reach
# wherever the build tree is.
# usage: unreachable_paths.sh BIN WORK PIPELINES_DIR
set -euo pipefail
bin=$1 work=$2 specs=$3
fail() { echo "FAIL: $*"; exit 1; }
rm -rf "$work" && mkdir -p "$work"
as_user=()
if [ "$(id -u)" -eq 0 ]; then
  if ! setpriv --reuid=54321 --regid=54321 --clear-groups true 2>/dev/null; then
    echo "SKIP: running as root and cannot switch to uid 54321 (setpriv), so every folder can be entered"
    exit 77
  fi
  work=$(mktemp -d /tmp/fovea-unreachable.XXXXXX)
  as_user=(env HOME="$work" TMPDIR="$work" setpriv --reuid=54321 --regid=54321 --clear-groups)
fi
trap 'chmod 755 "$work/shut" 2>/dev/null; [ ${#as_user[@]} -eq 0 ] || rm -rf "$work"' EXIT
mkdir -p "$work/bin" "$work/shut"
cp "$bin/fovea-volume-info" "$bin/resample-iso" "$bin/fovea-pipeline" "$specs/slice-interpolation.json" "$work/bin/"
"$bin/fovea-phantom" marschner-lobb --size 6 -o "$work/shut/in.nrrd"
"$bin/fovea-phantom" marschner-lobb --size 6 -o "$work/in.nrrd"
chmod 755 "$work" "$work/bin" && chmod 644 "$work/in.nrrd" "$work/bin/slice-interpolation.json"
chmod 000 "$work/shut"
expect() {  # expect CODE REGEX COMMAND...: exit CODE and a one-line message matching REGEX
  local code=$1 regex=$2; shift 2
  set +e; message=$("${as_user[@]}" "$@" 2>&1); rc=$?; set -e
  [ $rc -eq "$code" ] || fail "$* exited $rc, not $code ($message)"
  [ "$(printf '%s\n' "$message" | wc -l)" -eq 1 ] || fail "$*: not one line: $message"
  [[ $message =~ $regex ]] || fail "$*: '$message' does not match '$regex'"
}
expect 1 "^fovea-volume-info: .*/shut/in.nrrd: cannot be reached: Permission denied$" "$work/bin/fovea-volume-info" "$work/shut/in.nrrd"
expect 1 "^resample-iso: .*/shut/sub/out.nrrd: output folder .*/shut/sub cannot be reached: Permission denied$" \
  "$work/bin/resample-iso" "$work/in.nrrd" -o "$work/shut/sub/out.nrrd"
expect 1 "^resample-iso: .*/shut/out.nrrd: output folder is not writable$" "$work/bin/resample-iso" "$work/in.nrrd" -o "$work/shut/out.nrrd"
# A batch's --input is checked where the spec is read (a usage error, exit 2, as for a missing one).
expect 2 "^fovea-pipeline: --input: .*/shut/in.nrrd: cannot be reached: Permission denied$" \
  "$work/bin/fovea-pipeline" run "$work/bin/slice-interpolation.json" --input "$work/shut/in.nrrd" --set output_dir="$work/out"
echo "unreachable paths: ok"
