#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Batch behaviour of fovea-pipeline (issue 8): parallel workers, one input's
# failure not stopping the others, the summary, resuming, --force, provenance
# and the memory budget.
# usage: pipeline_batch.sh BIN COMPARE WORK PIPELINES_DIR DATA_DIR
set -euo pipefail
bin=$1 compare=$2 work=$3 specs=$4 data=$5
rm -rf "$work" && mkdir -p "$work/in" && cd "$work"
fail() { echo "FAIL: $*"; exit 1; }
cp "$data/mr_epi_oblique_aniso_vox.nrrd" in/epi.nrrd
cp "$data/ct_chest_ctchest4.mha" in/chest.mha
head -c 20000 "$data/mr_epi_oblique_aniso_vox.nrrd" > in/truncated.nrrd  # a good header, then its data cut short
printf 'NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4\n\n' > in/broken.nrrd
spec=$specs/slice-interpolation.json
batch() { "$bin/fovea-pipeline" run "$spec" --input in/epi.nrrd --input in/broken.nrrd --input in/truncated.nrrd --input in/chest.mha \
            --set output_dir=out --plan estimate --quiet "$@"; }
count() { grep -c "\"status\": \"$1\"" "$2" || true; }

# Two workers, two bad inputs (one fails on its header before any work, one in its
# worker while reading data): the others complete, the summary says which failed, exit 1.
set +e; batch --jobs 2 --report summary.json; rc=$?; set -e
[ $rc -eq 1 ] || fail "a batch with a failed input exited $rc, not 1"
[ "$(count ok summary.json)" -eq 2 ] || fail "expected 2 inputs ok"; [ "$(count failed summary.json)" -eq 2 ] || fail "expected 2 failed"
grep -q '"workers": 2' summary.json || fail "expected 2 workers"
grep -q 'broken.nrrd' summary.json && grep -q 'truncated.nrrd' summary.json || fail "the failed inputs are not named"
[ -s out/epi_iso.nrrd ] && [ -s out/chest_iso.nrrd ] || fail "outputs of the good inputs are missing"
[ ! -e out/broken_iso.nrrd ] && [ ! -e out/truncated_iso.nrrd ] || fail "a failed input left an output"
[ -z "$(find out -name '.fovea-tmp*' -o -name '*.tmp*')" ] || fail "temporary files left behind"
# A worker's result equals the tool run alone.
"$bin/resample-iso" in/chest.mha --method auto --type int16 --compress --plan estimate --quiet -o alone.nrrd
"$compare" out/chest_iso.nrrd alone.nrrd --rtol 1e-6 --atol 1e-6 --ignore-metadata || fail "batch output differs from the tool alone"
# Provenance in the NRRD header.
for key in fovea_version fovea_pipeline_spec_hash fovea_pipeline_steps; do
  head -c 4096 out/epi_iso.nrrd | grep -aq "^$key:=" || fail "output header lacks $key"
done
head -c 4096 out/epi_iso.nrrd | grep -aq "^fovea_pipeline_steps:=input(in/epi.nrrd) > iso(resample-iso)" || fail "wrong step chain"

# Resume: the good inputs are skipped, the failed one is tried again.
before=$(stat -c %Y.%s out/epi_iso.nrrd)
set +e; batch --report again.json; rc=$?; set -e
[ $rc -eq 1 ] || fail "resumed batch exited $rc"
[ "$(count skipped again.json)" -eq 2 ] || fail "up-to-date inputs were not skipped"
[ "$(stat -c %Y.%s out/epi_iso.nrrd)" = "$before" ] || fail "a skipped output was rewritten"
# Another spec (a changed parameter) is not "up to date"; --force redoes regardless.
set +e; batch --set iso.method=cubic --report changed.json; set -e
[ "$(count skipped changed.json)" -eq 0 ] || fail "outputs of another spec counted as up to date"
set +e; batch --force --report forced.json; set -e
[ "$(count ok forced.json)" -eq 2 ] || fail "--force did not redo the inputs"

# Memory budget: nothing runs when one input alone exceeds it.
rm -rf out
set +e; batch --jobs 2 --max-memory 1M --report memory.json 2>/dev/null; rc=$?; set -e
[ $rc -eq 1 ] || fail "over-budget batch exited $rc"
grep -q 'exceeds --max-memory' memory.json || fail "no memory error in the summary"
[ -z "$(find out -name '*.nrrd' 2>/dev/null)" ] || fail "an over-budget input was run"
# Workers run the batch's own resolved inputs: a glob over a folder the batch writes into
# must not make workers pick up outputs, skip inputs or run one twice.
mkdir glob && cp in/epi.nrrd glob/a.nrrd && cp in/chest.mha glob/b.mha && cp in/epi.nrrd glob/c.nrrd && cp in/chest.mha glob/d.mha
"$bin/fovea-pipeline" run "$spec" --input 'glob/*' --set output_dir=glob --jobs 2 --plan estimate --quiet --report glob.json
[ "$(count ok glob.json)" -eq 4 ] || fail "a globbed batch did not run each input once"
[ "$(ls glob | tr '\n' ' ')" = "a.nrrd a_iso.nrrd b.mha b_iso.nrrd c.nrrd c_iso.nrrd d.mha d_iso.nrrd " ] || fail "globbed batch outputs: $(ls glob)"

# When the system refuses a worker process (a process limit), the batch still ends with its summary: each
# input that could not start is failed with the reason, and where a worker is running the batch waits for it
# and tries again. RLIMIT_NPROC binds only users other than root, so this runs as an unused uid (54321, which
# the ctest RESOURCE_LOCK uid-54321 keeps to one test at a time: the limit counts all of the uid's tasks), from
# a copy of the executable and inputs in a folder under /tmp that uid can reach wherever the build tree is
# (when run as root, as CI does, and the uid switch works).
if [ "$(id -u)" -eq 0 ] && command -v prlimit >/dev/null && setpriv --reuid=54321 --regid=54321 --clear-groups true 2>/dev/null; then
  cage=$(mktemp -d /tmp/fovea-nproc.XXXXXX)
  trap 'rm -rf "$cage"' EXIT
  cp "$bin/fovea-pipeline" "$spec" in/epi.nrrd in/chest.mha "$cage/"
  chmod 755 "$cage" && chown -R 54321:54321 "$cage"
  caged() {  # caged NPROC REPORT: the batch as uid 54321 with at most NPROC processes and threads of that uid
    # Two workers of one thread each whatever the machine's cores (--threads 2), so that the counts hold. Under
    # the sanitizers LeakSanitizer's exit check forks a tracer, which the limit refuses: no leak check here.
    (cd "$cage" && env HOME="$cage" TMPDIR="$cage" ASAN_OPTIONS=detect_leaks=0 setpriv --reuid=54321 --regid=54321 --clear-groups prlimit --nproc="$1" \
       ./fovea-pipeline run slice-interpolation.json --input epi.nrrd --input chest.mha --set output_dir=out \
       --jobs 2 --threads 2 --plan estimate --quiet --force --report "$2")
  }
  # The counts assume one task per process at start: a build whose libraries start threads when they load
  # (the sanitizer build links log4cplus, which starts a pool) skips these cases.
  if (cd "$cage" && setpriv --reuid=54321 --regid=54321 --clear-groups prlimit --nproc=1 ./fovea-pipeline --version >/dev/null 2>&1); then
    set +e; caged 1 nproc1.json 2>"$cage/nproc1.err"; rc=$?; set -e
    [ $rc -eq 1 ] || fail "a batch that could start no worker exited $rc, not 1 ($(cat "$cage/nproc1.err"))"
    grep -q '"workers": 2' "$cage/nproc1.json" || fail "the limited batch did not plan 2 workers"
    [ "$(count failed "$cage/nproc1.json")" -eq 2 ] && [ "$(grep -c 'cannot start a worker process: Resource temporarily unavailable' "$cage/nproc1.json")" -eq 2 ] \
      || fail "inputs whose worker could not start are not failed with the reason in the summary ($(cat "$cage/nproc1.err"))"
    # Room for the batch and one worker: the second input starts when the first has ended.
    caged 2 nproc2.json 2>"$cage/nproc2.err" || fail "a batch with room for one worker at a time failed: $(cat "$cage/nproc2.err")"
    [ "$(count ok "$cage/nproc2.json")" -eq 2 ] || fail "a batch with room for one worker at a time did not run both inputs"
  else
    echo "pipeline batch: process-limit cases skipped: this build starts threads as it loads"
  fi
fi
echo "pipeline batch: ok"
