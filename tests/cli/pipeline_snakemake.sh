#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# `fovea-pipeline export --snakemake` run by a real Snakemake (issues 8, 23), on this machine (local) or
# through Snakemake's SLURM executor on a single-node SLURM cluster this script starts (slurm):
# - the workflow does not depend on the inputs (the same Snakefile for 1 and 4 of them), the sample sheet
#   carries each input's memory estimate, and an input whose header is unreadable is rejected at export;
# - the outputs equal the direct `fovea-pipeline run` batch's, bit for bit;
# - an input whose data is broken (its header reads) fails its own job and no other;
# - a rerun runs nothing for the inputs that are done, and only the repaired input after a repair.
# slurm also checks every job's requested memory against its measured peak (sacct MaxRSS).
# usage: pipeline_snakemake.sh local|slurm BIN WORK PIPELINES_DIR DATA_DIR VENV
set -euo pipefail
mode=$1 bin=$2 work=$3 specs=$4 data=$5 venv=$6
here=$(cd "$(dirname "$0")" && pwd)
fail() { echo "FAIL: $*"; exit 1; }
# One environment for both modes (ctest runs them one at a time: RESOURCE_LOCK snakemake-venv).
if ! "$venv/bin/python" -c 'import snakemake, snakemake_executor_plugin_slurm' 2>/dev/null; then
  python3 -m venv "$venv" || fail "python3 -m venv failed (Debian: python3-venv)"
  "$venv/bin/pip" install -q snakemake snakemake-executor-plugin-slurm ||
    fail "pip install snakemake snakemake-executor-plugin-slurm failed (PyPI unreachable?)"
fi
snakemake=$venv/bin/snakemake

rm -rf "$work" && mkdir -p "$work/in" && cd "$work"
cp "$data/mr_epi_oblique_aniso_vox.nrrd" in/epi.nrrd
cp "$data/ct_chest_ctchest4.mha" in/chest.mha
cp "$data/mr_brain_pd_oblique_series.nrrd" in/pd.nrrd
# Broken data behind a readable header: passes export's validation, fails in its job.
head -c 400000 "$data/ct_chest_ctchest4.nrrd" > in/truncated.nrrd
printf 'NRRD0004\nthis is no header\n' > in/unreadable.nrrd
spec=$specs/slice-interpolation.json
good=(--input in/epi.nrrd --input in/chest.mha --input in/pd.nrrd)

# Jobs and the direct batch on the same 2 threads with the same FFTW planning: the same bits.
"$bin/fovea-pipeline" run "$spec" "${good[@]}" --set output_dir=direct --plan estimate --threads 2 --quiet --report direct.json

# Nothing is written when every input is rejected.
set +e
"$bin/fovea-pipeline" export --snakemake "$spec" --input in/unreadable.nrrd -o none 2> none.err
rc=$?
set -e
[ $rc -eq 1 ] || fail "an export of only an unreadable input exited $rc, not 1"
grep -q 'every input was rejected; nothing written' none.err || fail "no 'nothing written': $(cat none.err)"
[ ! -e none ] || fail "an export that rejected every input wrote $(find none)"

# One input and four give the same Snakefile: the inputs are the sample sheet's.
"$bin/fovea-pipeline" export --snakemake "$spec" --input in/epi.nrrd --set output_dir=engine -o one 2>/dev/null
set +e
"$bin/fovea-pipeline" export --snakemake "$spec" "${good[@]}" --input in/truncated.nrrd --input in/unreadable.nrrd \
  --set output_dir=engine --plan estimate --threads-per-job 2 -o batch 2> export.err
rc=$?
set -e
[ $rc -eq 1 ] || fail "export with a rejected input exited $rc, not 1: $(cat export.err)"
grep -q '^fovea-pipeline: rejected in/unreadable.nrrd: unreadable header' export.err || fail "the unreadable input was not reported: $(cat export.err)"
grep -q 'exported 4 of 5 inputs' export.err || fail "export did not count 4 of 5: $(cat export.err)"
cmp -s one/workflow/Snakefile batch/workflow/Snakefile || fail "the Snakefile depends on the inputs"
[ "$(grep -cv '^#' batch/config/samples.tsv)" -eq 5 ] || fail "samples.tsv should have a header and 4 rows"
grep -q 'unreadable' batch/config/samples.tsv && fail "the rejected input is in the sample sheet"
grep -q '^in/unreadable.nrrd	' batch/config/rejected.tsv || fail "rejected.tsv does not list the unreadable input"
grep -q '^threads_per_job: 2$' batch/config/config.yaml || fail "threads_per_job is not 2"
grep -q '^epi	\.\./in/epi.nrrd	[1-9][0-9]*$' batch/config/samples.tsv || fail "no relative path and mem_mb for epi: $(cat batch/config/samples.tsv)"
grep -q '^run_from: "\.\."$' batch/config/config.yaml || fail "run_from is not the export's folder seen from the workflow"
grep -q '"output_dir": "engine"' batch/config/spec.json || fail "output_dir is not kept as given (relative to run_from)"
if grep -q "$work" batch/workflow/Snakefile batch/config/*; then fail "absolute paths of the work folder in the workflow"; fi
# Names Snakemake cannot take are rejected at export, and the others go on.
cp in/epi.nrrd 'in/{brace}.nrrd'
set +e
"$bin/fovea-pipeline" export --snakemake "$spec" --input 'in/{brace}.nrrd' --input in/epi.nrrd -o braces 2> braces.err
rc=$?
set -e
[ $rc -eq 1 ] && grep -q 'rejected in/{brace}.nrrd: its path holds { or }' braces.err || fail "a { } name was not rejected: $(cat braces.err)"
rm 'in/{brace}.nrrd'

cd batch
if [ "$mode" = slurm ]; then
  # shellcheck source=slurm_cluster.sh
  source "$here/slurm_cluster.sh"
  trap slurm_cluster_stop EXIT
  rc=0
  slurm_cluster_start "$work/cluster" || rc=$?
  [ $rc -eq 77 ] && { echo "SKIP: no SLURM cluster can be started here (see the line above)"; exit 77; }
  [ $rc -eq 0 ] || fail "the SLURM cluster did not start"
  # The plugin polls sacct 40 s after submitting, then every 10 s and more; short jobs need less.
  run=("$snakemake" --profile profiles/slurm
       --default-resources "slurm_account=$FOVEA_SLURM_ACCOUNT" "slurm_partition=$FOVEA_SLURM_PARTITION"
       --seconds-between-status-checks 1 --slurm-init-seconds-before-status-checks 1)
else
  run=("$snakemake" --cores 2 --keep-going)
fi

set +e
"${run[@]}" > ../run1.log 2>&1
rc=$?
set -e
[ $rc -ne 0 ] || fail "snakemake succeeded although one input's data is broken"
for stem in epi chest pd; do
  [ -s ../engine/.fovea-pipeline/jobs/$stem.json ] || fail "$stem's job did not finish: $(tail -20 ../run1.log)"
  "$bin/fovea-volume-compare" ../engine/${stem}_iso.nrrd ../direct/${stem}_iso.nrrd --rtol 0 --atol 0 --ignore-metadata ||
    fail "$stem differs from the direct batch"
done
[ -e ../engine/.fovea-pipeline/jobs/truncated.json ] && fail "the broken input's job wrote a manifest"
grep -q 'truncated' logs/truncated.log || fail "the broken input's log does not name it: $(cat logs/truncated.log)"

if [ "$mode" = slurm ]; then
  # Every job asked for its sample's mem_mb plus the job overhead, and what it held at once fits in that:
  # the Snakemake of the job's batch script and the one of its job step (sacct's MaxRSS of the steps; its
  # 1 s sampling misses a fovea-pipeline that runs for a fraction of a second), plus fovea-pipeline's own
  # peak in that job (its --report, logs/SAMPLE.json). The cluster also kills a job whose sampled RSS
  # exceeds its request (JobAcctGatherParams=OverMemoryKill; no cgroups in a container).
  sacct -X -n -P -o JobID,ReqMem,State,ReqCPUS > ../jobs.txt
  sacct -n -P -o JobID,MaxRSS > ../steps.txt
  python3 - ../jobs.txt ../steps.txt config/samples.tsv config/config.yaml logs <<'PY' || fail "a job's memory exceeded its request, or its request is not its sample's"
import json, sys
def mib(text):  # sacct sizes: 123K, 45M, 1.5G (binary units)
    if not text: return 0.0
    unit = {"K": 1 / 1024, "M": 1.0, "G": 1024.0}.get(text[-1])
    return float(text[:-1]) * unit if unit else float(text) / 2**20
jobs = [l.split("|") for l in open(sys.argv[1]).read().split("\n") if l]
snakemake = {}
for line in open(sys.argv[2]).read().split("\n"):
    if line:
        step, rss = line.split("|")
        snakemake[step.split(".")[0]] = snakemake.get(step.split(".")[0], 0.0) + mib(rss)
overhead = int(next(l.split(":")[1] for l in open(sys.argv[4]) if l.startswith("job_overhead_mb:")))
sheet = {}
for line in open(sys.argv[3]):
    if not line.startswith("#") and not line.startswith("sample\t"):
        name, _, mem = line.rstrip("\n").split("\t")
        sheet[name] = int(mem)
# fovea-pipeline's own peak in each sample's job, from the job's report.
peak = {}
for name in sheet:
    try:
        report = json.load(open(f"{sys.argv[5]}/{name}.json"))
        peak[name] = max(s.get("peak_rss_mib") or 0 for s in report["inputs"][0]["steps"])
    except (OSError, KeyError, ValueError):
        peak[name] = None  # the failed job's report has no steps
bad = 0
done = [j for j in jobs if j[2] == "COMPLETED"]
print(f"{len(jobs)} SLURM jobs, {len(done)} completed")
for job_id, req, state, cpus in done:
    if cpus != "2":
        print(f"job {job_id} asked for {cpus} CPUs, not --threads-per-job 2"); bad += 1
    # A job is known by its request: the sample's mem_mb + the overhead (chest and truncated share one).
    fovea = max(peak[name] or 0 for name, mem in sheet.items() if mem + overhead == round(mib(req)))
    held = snakemake.get(job_id, 0.0) + fovea
    print(f"job {job_id}: --mem {req}, Snakemake steps' MaxRSS {snakemake.get(job_id, 0.0):.0f} + fovea-pipeline's peak {fovea:.0f} = {held:.0f} MiB")
    if snakemake.get(job_id, 0.0) <= 0 or fovea <= 0 or held > mib(req): bad += 1
# --mem is Snakemake's mem_mb, which SLURM reads as MiB (so each request is ~5 % larger than meant).
asked = sorted(round(mib(j[1])) for j in jobs)
wanted = sorted(m + overhead for m in sheet.values())
print("requested", asked, "sample sheet + overhead", wanted)
if asked != wanted or len(done) < 3: bad += 1  # one job per sample, each asking its own
sys.exit(1 if bad else 0)
PY
fi

# A rerun has nothing to do for the finished inputs ...
"$snakemake" --dry-run > ../dry.log 2>&1 || true
grep -q 'truncated' ../dry.log || fail "the failed input is not to be redone"
for stem in epi chest pd; do
  if grep -q "sample=$stem\b" ../dry.log; then fail "snakemake would rerun the finished input $stem"; fi
done
# ... and after the repair it redoes only the repaired one.
cp "$data/ct_chest_ctchest4.nrrd" ../in/truncated.nrrd
before=$(stat -c %.9Y ../engine/epi_iso.nrrd)
"${run[@]}" > ../run2.log 2>&1 || fail "the rerun failed: $(tail -20 ../run2.log)"
[ "$(stat -c %.9Y ../engine/epi_iso.nrrd)" = "$before" ] || fail "the rerun redid a finished input"
"$bin/fovea-pipeline" run "$spec" --input ../in/truncated.nrrd --set output_dir=../direct --plan estimate --threads 2 --quiet
"$bin/fovea-volume-compare" ../engine/truncated_iso.nrrd ../direct/truncated_iso.nrrd --rtol 0 --atol 0 --ignore-metadata ||
  fail "the repaired input's output differs from the direct run's"
"$snakemake" --dry-run 2>&1 | grep -q "Nothing to be done" || fail "snakemake would rerun finished inputs"
if [ "$mode" = local ]; then
  # Relative paths in vars mean what they meant where the export was made (the jobs run there): the
  # README's registration example, compared with the direct run.
  cd "$work"
  cp "$specs/data/example-rigid.tfm" reg.tfm
  reg=(--input in/epi.nrrd --set vars.transform=reg.tfm --set vars.reference=in/epi.nrrd --plan estimate)
  "$bin/fovea-pipeline" run registration-resampling "${reg[@]}" --set output_dir=reg-direct --threads 2 --quiet
  "$bin/fovea-pipeline" export --snakemake registration-resampling "${reg[@]}" --set output_dir=reg-engine --threads-per-job 2 -o reg-batch 2>/dev/null
  (cd reg-batch && "$snakemake" --cores 2 --quiet > ../reg.log 2>&1) || fail "the registration workflow failed: $(tail -20 reg.log)"
  n=0
  for out in reg-direct/*.nrrd; do
    "$bin/fovea-volume-compare" "reg-engine/${out#reg-direct/}" "$out" --rtol 0 --atol 0 --ignore-metadata || fail "$out differs"
    n=$((n + 1))
  done
  [ $n -ge 1 ] || fail "the registration pipeline wrote no volume"
  # A generated input (the shipped X-ray preview's head phantom) runs as a job too.
  "$bin/fovea-pipeline" export --snakemake xray-preview --set output_dir=xray --plan estimate -o xray-batch 2>/dev/null
  grep -q '^phantom-head	phantom:0	' xray-batch/config/samples.tsv || fail "no phantom row: $(cat xray-batch/config/samples.tsv)"
  (cd xray-batch && "$snakemake" --cores 2 --quiet > ../xray.log 2>&1) || fail "the phantom workflow failed: $(tail -20 xray.log)"
  [ -s xray/phantom-head_frontal.png ] && [ -s xray/.fovea-pipeline/jobs/phantom-head.json ] || fail "the phantom job wrote no preview"
fi
echo "pipeline snakemake export ($mode): ok"
