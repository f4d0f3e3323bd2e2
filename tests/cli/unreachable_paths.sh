#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# An input or output behind a folder the user may not enter is "cannot be reached: Permission denied", not "no
# such file" or "does not exist": the user has to fix a permission, not a path. Root enters every folder, so as
# root the tools run as an unused uid (setpriv), from copies in a folder under /tmp that the uid can reach
# wherever the build tree is.
# usage: unreachable_paths.sh BIN WORK
set -euo pipefail
bin=$1 work=$2
fail() { echo "FAIL: $*"; exit 1; }
rm -rf "$work" && mkdir -p "$work"
as_user=()
if [ "$(id -u)" -eq 0 ]; then
  command -v setpriv >/dev/null || fail "setpriv is missing: cannot test as another user"
  as_user=(setpriv --reuid=54321 --regid=54321 --clear-groups)
  work=$(mktemp -d /tmp/fovea-unreachable.XXXXXX)
fi
trap 'chmod 755 "$work/shut" 2>/dev/null; [ ${#as_user[@]} -eq 0 ] || rm -rf "$work"' EXIT
mkdir -p "$work/bin" "$work/shut"
cp "$bin/fovea-volume-info" "$bin/resample-iso" "$work/bin/"
"$bin/fovea-phantom" marschner-lobb --size 6 -o "$work/shut/in.nrrd"
"$bin/fovea-phantom" marschner-lobb --size 6 -o "$work/in.nrrd"
chmod 755 "$work" "$work/bin" && chmod 644 "$work/in.nrrd"
chmod 000 "$work/shut"
expect() {  # expect REGEX COMMAND...: exit 1 and a one-line message matching REGEX
  local regex=$1; shift
  set +e; message=$("${as_user[@]}" "$@" 2>&1); rc=$?; set -e
  [ $rc -eq 1 ] || fail "$* exited $rc, not 1 ($message)"
  [ "$(printf '%s\n' "$message" | wc -l)" -eq 1 ] || fail "$*: not one line: $message"
  [[ $message =~ $regex ]] || fail "$*: '$message' does not match '$regex'"
}
expect "^fovea-volume-info: .*/shut/in.nrrd: cannot be reached: Permission denied$" "$work/bin/fovea-volume-info" "$work/shut/in.nrrd"
expect "^resample-iso: .*/shut/sub/out.nrrd: output folder .*/shut/sub cannot be reached: Permission denied$" \
  "$work/bin/resample-iso" "$work/in.nrrd" -o "$work/shut/sub/out.nrrd"
expect "^resample-iso: .*/shut/out.nrrd: output folder is not writable$" "$work/bin/resample-iso" "$work/in.nrrd" -o "$work/shut/out.nrrd"
echo "unreachable paths: ok"
