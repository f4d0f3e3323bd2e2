#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Nothing lost (issue 10): a tool killed with SIGKILL in the middle of its write
# leaves the input untouched and no output (its temporary folder is removed by
# the next write of that target); a write past a file-size limit (ulimit -f)
# fails with one clear line and leaves nothing behind, for a tool and for a
# pipeline batch.
# usage: nothing_lost.sh BIN WORK SPECS
set -euo pipefail
bin=$1 work=$2 specs=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work"
fail() { echo "FAIL: $*"; exit 1; }
"$bin/fovea-phantom" head --size 128 --supersample 1 -o in.nrrd --quiet
before=$(sha256sum in.nrrd)

# SIGKILL once the write has started (its temporary folder exists); 256^3 floats at the smallest level on one
# thread take about half a second to deflate (the default level on two threads: 0.1 s).
"$bin/resample-iso" in.nrrd --factor 2 --compress=3 --threads 1 --quiet -o out.nrrd &
pid=$!
for _ in $(seq 1 3000); do
  ls -d .fovea-tmp-out.nrrd-* >/dev/null 2>&1 && break
  kill -0 $pid 2>/dev/null || fail "resample-iso finished before it could be killed mid-write"
  sleep 0.01
done
kill -9 $pid; wait $pid 2>/dev/null || true
[ ! -e out.nrrd ] || fail "a killed write left out.nrrd"
[ "$(sha256sum in.nrrd)" = "$before" ] || fail "the input changed"
ls -d .fovea-tmp-out.nrrd-* >/dev/null 2>&1 || fail "expected the killed run's temporary folder (test premise)"
"$bin/resample-iso" in.nrrd --factor 1.5 --quiet -o out.nrrd
[ -s out.nrrd ] || fail "the next run did not write"
! ls -d .fovea-tmp-* >/dev/null 2>&1 || fail "the killed run's temporary folder was not cleaned up"

# A compressed write past a file-size limit, in every format (fovea's own writers, issue 20): the same.
for out in big.nrrd big.nhdr big.mha big.mhd big.nii.gz; do
  set +e
  err=$( (ulimit -f 512; "$bin/resample-iso" in.nrrd --factor 2 --compress -o "$out") 2>&1 >/dev/null ); rc=$?
  set -e
  [ $rc -eq 1 ] || fail "a compressed $out past ulimit -f exited $rc: $err"
  [ "$(printf '%s\n' "$err" | wc -l)" -eq 1 ] || fail "$out: expected one line on stderr, got: $err"
  printf '%s' "$err" | grep -q "$out: write failed: the file would exceed the file-size limit" || fail "$out: unclear error: $err"
  [ -z "$(ls -A | grep -v '^in.nrrd$' | grep -v '^out.nrrd$')" ] || fail "$out: a failed compressed write left $(ls -A)"
done

# A file-size limit: one line, exit 1, no output, no temporary files.
set +e
err=$( (ulimit -f 1024; "$bin/resample-iso" in.nrrd --factor 2 -o big.nrrd) 2>&1 >/dev/null ); rc=$?
set -e
[ $rc -eq 1 ] || fail "a write past ulimit -f exited $rc: $err"
[ "$(printf '%s\n' "$err" | wc -l)" -eq 1 ] || fail "expected one line on stderr, got: $err"
printf '%s' "$err" | grep -q "big.nrrd" || fail "the error does not name the file: $err"
[ ! -e big.nrrd ] && ! ls -d .fovea-tmp-* >/dev/null 2>&1 || fail "a failed write left files behind"
[ "$(sha256sum in.nrrd)" = "$before" ] || fail "the input changed"

# The same for a pipeline batch: every input fails cleanly, exit 1, the summary says why.
cp in.nrrd second.nrrd
set +e
(ulimit -f 1024; "$bin/fovea-pipeline" run "$specs/slice-interpolation.json" --input in.nrrd --input second.nrrd \
   --set iso.factor=2 --set iso.type=float --set iso.compress=false --set output_dir=batch --jobs 2 --quiet --report summary.json)
rc=$?
set -e
[ $rc -eq 1 ] || fail "the limited batch exited $rc"
[ "$(grep -c '"status": "failed"' summary.json)" -eq 2 ] || fail "expected both inputs to fail"
[ -z "$(find batch -name '*.nrrd' -o -name '.fovea-tmp-*')" ] || fail "the failed batch left files behind"
echo "nothing lost: ok ($err)"
