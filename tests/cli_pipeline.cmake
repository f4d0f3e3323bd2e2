# SPDX-License-Identifier: GPL-3.0-or-later
# fovea-pipeline: spec validation, the shipped pipelines (goldens on real data,
# equality with the tools run one by one), batches, the schema, the Snakemake export.
set(PIPELINES ${PROJECT_SOURCE_DIR}/pipelines)
set(SPECS ${WORK}/pipeline-specs)
file(MAKE_DIRECTORY ${SPECS})

# --- Bad specs: one line naming the JSON path, exit 2, nothing run (no output folder made) ---
function(fovea_bad_spec name regex json)
  set(out ${WORK}/pipeline-bad-${name}-out)
  string(REPLACE "@OUT@" "${out}" json "${json}")
  file(WRITE ${SPECS}/${name}.json "${json}")
  fovea_expect_failure(pipeline-${name} 2 "${regex}" OUTPUT ${out} COMMAND fovea-pipeline run ${SPECS}/${name}.json ${ARGN})
endfunction()
set(GOOD_INPUT "\"inputs\": {\"phantom\": {\"object\": \"head\", \"size\": 8}}, \"output_dir\": \"@OUT@\"")
fovea_bad_spec(unknown-tool "^fovea-pipeline: steps\\[0\\]\\.tool: unknown tool 'resample' \\(step tools: resample-iso, "
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample\"}]}")
fovea_bad_spec(unknown-param "^fovea-pipeline: steps\\[1\\]\\.params\\.spacings: unknown parameter of resample-iso$"
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"fvr-project\", \"save\": \"a.png\"}, {\"tool\": \"resample-iso\", \"from\": \"input\", \"params\": {\"spacings\": 1}}]}")
fovea_bad_spec(wrong-type "^fovea-pipeline: steps\\[0\\]\\.params\\.spacing: expected a number or 3 numbers"
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"params\": {\"spacing\": [1, 2]}}]}")
fovea_bad_spec(bad-choice "^fovea-pipeline: steps\\[0\\]\\.params\\.method: expected one of auto, freq, "
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"params\": {\"method\": \"sinc\"}}]}")
fovea_bad_spec(dangling-from "^fovea-pipeline: steps\\[1\\]\\.from: 'isotropic' is not the input or an earlier step \\(input, iso\\)$"
  "{${GOOD_INPUT}, \"steps\": [{\"name\": \"iso\", \"tool\": \"resample-iso\"}, {\"tool\": \"fvr-project\", \"from\": \"isotropic\", \"save\": \"a.png\"}]}")
fovea_bad_spec(missing-input "^fovea-pipeline: inputs\\[1\\]: .*/no-such-volume.nrrd: no such file$"
  "{\"inputs\": [\"${WORK}/head32.nrrd\", \"${WORK}/no-such-volume.nrrd\"], \"output_dir\": \"@OUT@\", \"steps\": [{\"tool\": \"resample-iso\"}]}")
set_tests_properties("bad input: pipeline-missing-input" PROPERTIES FIXTURES_REQUIRED "cli_input;head32")
fovea_bad_spec(empty-glob "^fovea-pipeline: inputs: '.*/nothing-\\*.nrrd' matches no file$"
  "{\"inputs\": \"${WORK}/nothing-*.nrrd\", \"output_dir\": \"@OUT@\", \"steps\": [{\"tool\": \"resample-iso\"}]}")
fovea_bad_spec(output-param "^fovea-pipeline: steps\\[0\\]\\.params\\.output: set by the step's \"save\"$"
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"params\": {\"output\": \"x.nrrd\"}}]}")
fovea_bad_spec(unknown-placeholder "^fovea-pipeline: steps\\[0\\]\\.save: unknown placeholder \\{subject\\} \\(known: "
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"save\": \"{subject}.nrrd\"}]}")
fovea_bad_spec(unknown-key "^fovea-pipeline: steps\\[0\\]\\.param: unknown key \\(expected one of "
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"param\": {}}]}")
fovea_bad_spec(no-steps "^fovea-pipeline: steps: expected a non-empty array of steps$" "{${GOOD_INPUT}, \"steps\": []}")
fovea_bad_spec(not-json "^fovea-pipeline: .*/not-json.json: not valid JSON: " "{\"steps\": [")
fovea_bad_spec(bad-phantom "^fovea-pipeline: inputs\\.phantom\\.size: "
  "{\"inputs\": {\"phantom\": {\"object\": \"head\", \"size\": [8, 8]}}, \"output_dir\": \"@OUT@\", \"steps\": [{\"tool\": \"resample-iso\"}]}")
fovea_bad_spec(bad-set "^fovea-pipeline: --set iso\\.spacing: expected 1 or 3 values, got 2$"
  "{${GOOD_INPUT}, \"steps\": [{\"name\": \"iso\", \"tool\": \"resample-iso\", \"save\": \"a.nrrd\"}]}" --set iso.spacing=1,2)
fovea_bad_spec(bad-output-format "^fovea-pipeline: steps\\[0\\] \\(iso\\), input phantom head: .*a\\.png: unsupported volume format '\\.png'$"
  "{${GOOD_INPUT}, \"steps\": [{\"name\": \"iso\", \"tool\": \"resample-iso\", \"save\": \"a.png\"}]}")

# --- The shipped pipelines ---
foreach(spec slice-interpolation xray-preview registration-resampling)
  # By name, from a folder that holds nothing: the build tree's copy of the shipped spec is found beside bin/,
  # and the data its vars name beside the spec ({spec_dir}).
  add_test(NAME "pipeline: ${spec} validates (dry run)" COMMAND ${BIN}/fovea-pipeline run ${spec} --dry-run)
  set_tests_properties("pipeline: ${spec} validates (dry run)" PROPERTIES LABELS cli PASS_REGULAR_EXPRESSION "\"spec_hash\""
                       WORKING_DIRECTORY ${WORK})
  add_test(NAME "pipeline: ${spec} equals its tools run one by one"
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_equals_tools.sh ${spec} ${BIN} ${BIN}/fovea-volume-compare
            ${WORK}/pipeline-equals-${spec} ${PIPELINES} ${FOVEA_TEST_DATA})
  set_tests_properties("pipeline: ${spec} equals its tools run one by one" PROPERTIES LABELS "cli;realdata")
endforeach()
# --dry-run estimates memory as a run does and refuses the same way (issue 22 item 5).
add_test(NAME "pipeline: --dry-run refuses an input over --max-memory as the run does"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_dry_run_memory.sh ${BIN} ${WORK}/pipeline-dry-run-memory)
set_tests_properties("pipeline: --dry-run refuses an input over --max-memory as the run does" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "dry run and run both refuse at")
# The memory estimate (batch workers, an exported job's mem_mb) bounds each run's measured peak (issue 23).
# Not under the sanitizers, whose shadow memory is no part of what fovea's own runs hold.
if(NOT FOVEA_SANITIZE)
  fovea_python_check("pipeline: the memory estimate bounds the measured peak RSS (real volumes, 1 and 8 threads)"
                     pipeline_memory_bound.py ${WORK}/pipeline-memory-bound "cli;realdata")
endif()
# Counts agree with their nouns (issue 22 item 6): one output is "1 output".
add_test(NAME "pipeline: the progress line says 1 output"
  COMMAND ${BIN}/fovea-pipeline run slice-interpolation --input ${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd
          --set output_dir=${WORK}/pipeline-one-output --force)
set_tests_properties("pipeline: the progress line says 1 output" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "ok .*mr_epi_oblique_aniso_vox.nrrd \\(1 output, [0-9.]+ s\\)")
add_test(NAME "pipeline: batch (workers, failures, summary, resume, provenance, memory budget)"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_batch.sh ${BIN} ${BIN}/fovea-volume-compare ${WORK}/pipeline-batch
          ${PIPELINES} ${FOVEA_TEST_DATA})
set_tests_properties("pipeline: batch (workers, failures, summary, resume, provenance, memory budget)" PROPERTIES LABELS "cli;realdata"
  RESOURCE_LOCK uid-54321)

# pipelines/schema.json is generated from the tools' parameter tables; it must be current.
add_test(NAME "pipeline: schema.json is what the tools declare"
  COMMAND ${CMAKE_COMMAND} -DBIN=${BIN} -DSCHEMA=${PIPELINES}/schema.json -DWORK=${WORK} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_schema.cmake)
set_tests_properties("pipeline: schema.json is what the tools declare" PROPERTIES LABELS cli)

# Goldens of the shipped pipelines on real data (small grids keep the golden files small).
function(fovea_pipeline_golden name spec output)
  cmake_parse_arguments(G "" "RTOL;ATOL" "" ${ARGN})
  set(dir ${WORK}/pipeline-golden-${name})
  string(REPLACE ";" "|" args "${PIPELINES}/${spec}.json;--plan;estimate;--quiet;--set;output_dir=${dir};${G_UNPARSED_ARGUMENTS}")
  add_test(NAME "golden: pipeline_${name}"
    COMMAND ${CMAKE_COMMAND} -DTOOL=${BIN}/fovea-pipeline "-DARGS=run|${args}" -DPRODUCED=${dir}/${output}
            -DGOLDEN=${CMAKE_CURRENT_SOURCE_DIR}/golden/pipeline_${name}.nrrd -DCOMPARE=${BIN}/fovea-volume-compare
            -DRTOL=${G_RTOL} -DATOL=${G_ATOL} -DCOMPARE_ARGS=--ignore-metadata -P ${CMAKE_CURRENT_SOURCE_DIR}/golden/run_golden.cmake)
  set_tests_properties("golden: pipeline_${name}" PROPERTIES LABELS "golden;realdata")
endfunction()
# Tolerances derived as cli_tests.cmake says: an int16 output (ATOL 1: a .5 boundary may round either way);
# the check image's [0, 1] shades of a freq resampling (4 eps L max|volume| / window width, L 40, about 1e-5:
# ATOL 1e-4); FVR on the EPI (L about 40, max|b| 80720: 4 eps L max|b| = 0.77).
fovea_pipeline_golden(slice_interpolation_chest slice-interpolation ct_chest_ctchest4_iso.nrrd
  --input ${CHEST} --set iso.spacing=24.375,24.375,2.5 --set iso.clamp=true RTOL 0 ATOL 1.0)
fovea_pipeline_golden(registration_epi_check registration-resampling mr_epi_oblique_aniso_vox_check.nrrd
  --input ${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd --set vars.transform=${PIPELINES}/data/example-rigid.tfm
  --set vars.reference=${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd --set check.save={stem}_check.nrrd RTOL 0 ATOL 1e-4)
fovea_pipeline_golden(xray_preview_epi_frontal xray-preview mr_epi_oblique_aniso_vox_frontal.nrrd
  --input ${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd --set frontal.save={stem}_frontal.nrrd --set frontal.detector=48
  --set lateral.detector=48 --set progressive.detector=48 RTOL 0 ATOL 0.77)

# The Snakemake export, run by Snakemake itself (from PyPI, in a virtual environment kept in the build folder):
# on this machine, and through Snakemake's SLURM executor on a single-node SLURM cluster with accounting
# (munge, slurmctld, slurmd, slurmdbd on a private MariaDB) that the test installs, starts and stops by PID.
# Exit 77 (skipped) only where it cannot install (not root) or a foreign /etc/slurm/slurm.conf is in the way.
add_test(NAME "pipeline: exported Snakemake workflow equals the direct batch (local executor)"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_snakemake.sh local ${BIN} ${WORK}/pipeline-snakemake
          ${PIPELINES} ${FOVEA_TEST_DATA} ${CMAKE_BINARY_DIR}/snakemake-venv)
set_tests_properties("pipeline: exported Snakemake workflow equals the direct batch (local executor)" PROPERTIES
  LABELS "engine;realdata" TIMEOUT 900 PASS_REGULAR_EXPRESSION "pipeline snakemake export \\(local\\): ok" RESOURCE_LOCK snakemake-venv)
add_test(NAME "pipeline: exported Snakemake workflow on a real SLURM cluster equals the direct batch"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/pipeline_snakemake.sh slurm ${BIN} ${WORK}/pipeline-slurm
          ${PIPELINES} ${FOVEA_TEST_DATA} ${CMAKE_BINARY_DIR}/snakemake-venv)
set_tests_properties("pipeline: exported Snakemake workflow on a real SLURM cluster equals the direct batch" PROPERTIES
  LABELS "engine;slurm;realdata" TIMEOUT 1200 SKIP_RETURN_CODE 77 RESOURCE_LOCK snakemake-venv
  PASS_REGULAR_EXPRESSION "pipeline snakemake export \\(slurm\\): ok")

# Regressions from the adversarial review: outputs that would destroy inputs or escape output_dir.
fovea_bad_spec(output-is-an-input "^fovea-pipeline: steps\\[0\\] \\(resample-iso\\) for .*/head32.nrrd: its output .*/head32_iso.nrrd is the input "
  "{\"inputs\": [\"${WORK}/head32.nrrd\", \"${WORK}/head32_iso.nrrd\"], \"output_dir\": \"${WORK}\", \"steps\": [{\"tool\": \"resample-iso\", \"save\": \"{stem}_iso.nrrd\"}]}")
set_tests_properties("bad input: pipeline-output-is-an-input" PROPERTIES FIXTURES_REQUIRED "cli_input;head32;head32_iso")
add_test(NAME "cli fixture: head32_iso" COMMAND ${CMAKE_COMMAND} -E copy ${WORK}/head32.nrrd ${WORK}/head32_iso.nrrd)
set_tests_properties("cli fixture: head32_iso" PROPERTIES FIXTURES_SETUP head32_iso FIXTURES_REQUIRED head32 LABELS cli)
fovea_bad_spec(save-escapes "^fovea-pipeline: steps\\[0\\]\\.save: '\\.\\./x\\.nrrd' for phantom head is not a file path inside output_dir"
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"save\": \"../x.nrrd\"}]}")
fovea_bad_spec(save-empty-var-absolute "^fovea-pipeline: steps\\[0\\]\\.save: '/phantom-head.nrrd' for phantom head is not a file path inside"
  "{${GOOD_INPUT}, \"vars\": {\"site\": \"A\"}, \"steps\": [{\"tool\": \"resample-iso\", \"save\": \"{site}/{stem}.nrrd\"}]}" --set vars.site=)
fovea_bad_spec(integer-out-of-range "^fovea-pipeline: steps\\[0\\]\\.params\\.radius: expected an integer, got 4294967299 \\(out of range\\)$"
  "{${GOOD_INPUT}, \"steps\": [{\"tool\": \"resample-iso\", \"params\": {\"radius\": 4294967299}}]}")
fovea_bad_spec(two-writers "^fovea-pipeline: steps\\[1\\] \\(b\\) for phantom head: its output .*/same.fws is also written by steps\\[0\\] \\(a\\)"
  "{${GOOD_INPUT}, \"steps\": [{\"name\": \"a\", \"tool\": \"wavelet-preview\", \"params\": {\"stream\": \"{out}/same.fws\"}}, {\"name\": \"b\", \"tool\": \"wavelet-preview\", \"from\": \"input\", \"params\": {\"stream\": \"{out}/same.fws\"}}]}")
# (exit 1 like every tool's "output is an input": the spec is fine, the command line points at an input)
file(WRITE ${SPECS}/report-over-input.json "{\"inputs\": \"${WORK}/head32.nrrd\", \"output_dir\": \"${WORK}/pipeline-bad-report-over-input-out\", \"steps\": [{\"tool\": \"resample-iso\", \"save\": \"x.nrrd\"}]}")
fovea_expect_failure(pipeline-report-over-input 1 "^fovea-pipeline: .*/head32.nrrd: output is the same file as input " INPUT ${WORK}/head32.nrrd
  OUTPUT ${WORK}/pipeline-bad-report-over-input-out COMMAND fovea-pipeline run ${SPECS}/report-over-input.json --report ${WORK}/head32.nrrd)
set_tests_properties("bad input: pipeline-report-over-input" PROPERTIES FIXTURES_REQUIRED "cli_input;head32")

# The Snakemake export refuses what is not its own to replace, and --manifest is for one input (issue 23).
file(WRITE ${WORK}/foreign-workflow/workflow/Snakefile "rule all:\n    input: 'results.txt'\n")
fovea_expect_failure(pipeline-export-foreign-folder 2
  "^fovea-pipeline: -o: .*/foreign-workflow/workflow/Snakefile was not written by fovea-pipeline export; refusing to replace it \\(choose another folder\\)$"
  INPUT ${WORK}/foreign-workflow/workflow/Snakefile
  COMMAND fovea-pipeline export --snakemake slice-interpolation --input ${WORK}/head32.nrrd -o ${WORK}/foreign-workflow)
set_tests_properties("bad input: pipeline-export-foreign-folder" PROPERTIES FIXTURES_REQUIRED "cli_input;head32")
fovea_expect_failure(pipeline-export-to-a-file 2
  "^fovea-pipeline: -o: .*/head32.nrrd is a file; give the workflow's folder \\(export writes FOLDER/workflow/Snakefile, FOLDER/config/...\\)$"
  INPUT ${WORK}/head32.nrrd COMMAND fovea-pipeline export --snakemake slice-interpolation --input ${WORK}/head32.nrrd -o ${WORK}/head32.nrrd)
set_tests_properties("bad input: pipeline-export-to-a-file" PROPERTIES FIXTURES_REQUIRED "cli_input;head32")
fovea_expect_failure(pipeline-manifest-for-two-inputs 2 "^fovea-pipeline: --manifest: for one input \\(this run has 2 inputs\\)$"
  OUTPUT ${WORK}/pipeline-two-manifests/m.json
  COMMAND fovea-pipeline run slice-interpolation --input ${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd
          --input ${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd --set output_dir=${WORK}/pipeline-two-manifests
          --manifest ${WORK}/pipeline-two-manifests/m.json)
# --manifest makes its folder only when it writes the manifest: a failed run leaves no folder behind, and a folder
# that cannot be made is refused before the run.
fovea_expect_failure(pipeline-manifest-failed-run-makes-no-folder 1
  "^fovea-pipeline: failed .*/truncated.nrrd: input: .*/truncated.nrrd: truncated sample data: 10 of 256 bytes$"
  INPUT ${BAD}/truncated.nrrd OUTPUT ${WORK}/pipeline-manifest-failed/jobs
  COMMAND fovea-pipeline run slice-interpolation --input ${BAD}/truncated.nrrd
          --set output_dir=${WORK}/pipeline-manifest-failed/out --manifest ${WORK}/pipeline-manifest-failed/jobs/sub/m.json)
file(WRITE ${WORK}/pipeline-manifest-under-a-file "not a folder\n")
fovea_expect_failure(pipeline-manifest-folder-under-a-file 1
  "^fovea-pipeline: .*/pipeline-manifest-under-a-file/sub/m.json: its folder cannot be made: .*/pipeline-manifest-under-a-file is a file$"
  INPUT ${WORK}/pipeline-manifest-under-a-file
  COMMAND fovea-pipeline run slice-interpolation --input ${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd
          --set output_dir=${WORK}/pipeline-manifest-under-a-file-out --manifest ${WORK}/pipeline-manifest-under-a-file/sub/m.json)
