#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# --dry-run refuses what a run refuses (issue 22 item 5): the same estimate (what the process holds plus the
# chain's peak), the same one line on stderr, exit 1, nothing written.
# usage: pipeline_dry_run_memory.sh BIN WORK
set -u
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work"
dry=$("$bin/fovea-pipeline" run xray-preview --max-memory 150M --set output_dir="$work/out" --dry-run 2>&1 >"$work/plan.json")
dry_rc=$?
real=$("$bin/fovea-pipeline" run xray-preview --max-memory 150M --set output_dir="$work/out" 2>&1 | grep 'failed')
fail() { echo "FAIL: $*"; exit 1; }
[ "$dry_rc" -eq 1 ] || fail "the dry run exited $dry_rc, not 1: $dry"
pattern='^fovea-pipeline: failed phantom head: estimated peak memory ([0-9]+) MiB exceeds --max-memory 150 MiB$'
[[ "$dry" =~ $pattern ]] || fail "dry run said: $dry"
dry_mib=${BASH_REMATCH[1]}
[[ "$real" =~ $pattern ]] || fail "the run said: $real"
real_mib=${BASH_REMATCH[1]}
# The two processes hold about the same when they estimate (the libraries): within 3 MiB, or 2 % of the estimate
# where that is more (under AddressSanitizer, whose shadow pages and quarantine make what a process holds vary
# by a few MiB between runs: 422 against 426 MiB once).
diff=$(( dry_mib > real_mib ? dry_mib - real_mib : real_mib - dry_mib ))
tolerance=$(( dry_mib / 50 > 3 ? dry_mib / 50 : 3 ))
[ "$diff" -le "$tolerance" ] || fail "dry run estimates $dry_mib MiB, the run $real_mib MiB (more than $tolerance apart)"
grep -q "\"memory_estimate_mib\": $dry_mib" "$work/plan.json" || fail "the plan's memory_estimate_mib is not $dry_mib"
[ ! -e "$work/out" ] || [ -z "$(ls -A "$work/out" | grep -v '^.fovea-pipeline$')" ] || fail "outputs were written"
echo "dry run and run both refuse at $dry_mib / $real_mib MiB"
