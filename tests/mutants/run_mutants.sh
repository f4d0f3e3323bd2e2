#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# ./dev mutate [NAME...]: mutation testing. Each tests/mutants/NAME.patch is a plausible defect in a core path.
# For each one: apply it to a scratch copy of the tree (build/mutate/src, this commit plus the working tree's
# changes), rebuild incrementally (build/mutate/build), run the whole test suite, undo the patch. A mutant is
# KILLED when some test fails, SURVIVED when every test passes (a hole in the suite), NO-BUILD when it does not
# compile or apply (the patch has rotted: fix it). Exit status 0 only if every mutant was killed.
# Slow (one build and one ctest run per mutant, a few minutes each): not part of CI; run it before resolving
# a change to the tests and quote its table (build/mutate/report.md).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
work="$root/build/mutate"
src="$work/src" bld="$work/build"
jobs=$(nproc 2>/dev/null || echo 2)
mkdir -p "$work"

# The scratch tree: the repository as it is now (without build trees), refreshed on every run.
rm -rf "$src.new"
mkdir -p "$src.new"
# -m: every file gets the time of extraction, so the build below recompiles anything an interrupted earlier
# run left compiled from a mutated source (the copy's original times would be older than those objects).
(cd "$root" && tar --exclude=./.git --exclude=./build --exclude=./xray-preview-out -cf - .) | tar -xmf - -C "$src.new"
rm -rf "$src" && mv "$src.new" "$src"
(cd "$src" && git init -q && git add -A && git -c user.name=mutate -c user.email=mutate@localhost commit -q --allow-empty -m scratch)
cmake -S "$src" -B "$bld" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
echo "mutate: building the unmutated tree once" >&2
cmake --build "$bld" >/dev/null

patches=()
if [ $# -gt 0 ]; then
  for name in "$@"; do patches+=("$root/tests/mutants/${name%.patch}.patch"); done
else
  patches=("$root"/tests/mutants/*.patch)
fi

report="$work/report.md"
{
  echo "| mutant | what it breaks | result | tests that failed |"
  echo "|---|---|---|---|"
} > "$report.tmp"
bad=0
for patch in "${patches[@]}"; do
  name=$(basename "$patch" .patch)
  what=$(sed -n 's/^# what: //p' "$patch" | head -1)
  log="$work/$name.log"
  result="" failed=""
  if ! (cd "$src" && git apply "$patch") 2>"$log"; then
    result="NO-BUILD (does not apply)"
  elif ! cmake --build "$bld" >>"$log" 2>&1; then
    result="NO-BUILD (does not compile)"
  elif ctest --test-dir "$bld" -j "$jobs" --timeout 600 >>"$log" 2>&1; then
    result="SURVIVED"
  else
    result="killed"
    failed=$(sed -n '/The following tests FAILED:/,$p' "$log" | grep -E '^\s+[0-9]+ - ' | sed -E 's/^\s+[0-9]+ - //; s/ \((Failed|Timeout|SEGFAULT|Subprocess aborted|Not Run|Exception)\)$//' \
             | head -6 | paste -sd ';' - | sed 's/;/; /g')
    total=$(sed -n '/The following tests FAILED:/,$p' "$log" | grep -cE '^\s+[0-9]+ - ' || true)
    [ "$total" -gt 6 ] && failed="$failed; ... ($total in all)"
  fi
  (cd "$src" && git checkout -q -- . && git clean -qfd) || true
  [ "$result" = "killed" ] || bad=1
  echo "mutate: $name: $result${failed:+ ($failed)}" >&2
  echo "| $name | $what | $result | $failed |" >> "$report.tmp"
done
# Rebuild the unmutated tree so that the next run starts from it.
cmake --build "$bld" >/dev/null 2>&1 || true
mv "$report.tmp" "$report"
cat "$report"
exit $bad
