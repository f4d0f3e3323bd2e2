# SPDX-License-Identifier: GPL-3.0-or-later
# Command-line tests: golden files, bad input, pipes and reports.
set(BIN ${CMAKE_BINARY_DIR}/bin)
set(WORK ${CMAKE_CURRENT_BINARY_DIR}/cli-work)
set(BAD ${CMAKE_CURRENT_BINARY_DIR}/bad-inputs)
file(MAKE_DIRECTORY ${WORK} ${BAD})

# --- Golden files (tests/golden/*.nrrd; ./dev goldens regenerates them on purpose) ---
# fovea_golden(NAME TOOL ARGS... [RTOL r] [ATOL a]), each tolerance derived from how the samples are made
# (per sample |a - b| <= ATOL + RTOL |b|; eps = 2^-24, the float unit roundoff):
# - Double arithmetic rounded to float once (phantoms, spatial kernels): another libm or compiler can move a
#   double across a float rounding boundary, one float ulp = 2 eps |b|: RTOL 1e-6 (8 ulps). Near 0 the
#   relative bound fails; the intermediate terms are at most about max|b|, so ATOL 1e-6 max|b| (the default
#   1e-5 for the phantoms, whose max|b| is at most 82).
# - Float FFTs, whose rounding depends on the plan FFTW picks for the CPU: per sample about eps L max|b|, L the
#   sum of log2 lengths of the transforms (and of the interpolation taps) on the way; ATOL 4 eps L max|b|, RTOL 0.
#   The factor 4 covers plans other CPUs pick: on this machine FFTW_MEASURE's plans and thread counts moved
#   samples by 1/4 to 1/20 of eps L max|b| (session notes of issue 21).
# - Integer outputs: a float result within its rounding of a .5 boundary rounds either way: ATOL 1, RTOL 0.
# A Python check of tests/cli (python_check.sh: a venv in the build tree with the field's readers from PyPI):
# it prints one ok/FAIL line per check and passes with "0 failures".
function(fovea_python_check name script work labels)
  add_test(NAME "${name}"
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/python_check.sh ${CMAKE_BINARY_DIR}/python-check-venv ${script}
            ${BIN} ${FOVEA_TEST_DATA} ${work})
  set_tests_properties("${name}" PROPERTIES LABELS "${labels}" TIMEOUT 900 PASS_REGULAR_EXPRESSION "\n0 failures\n"
                       RESOURCE_LOCK python-check-venv)
endfunction()

function(fovea_golden name tool)
  cmake_parse_arguments(G "" "RTOL;ATOL" "" ${ARGN})
  if(NOT DEFINED G_RTOL)
    set(G_RTOL 1e-6)
  endif()
  if(NOT DEFINED G_ATOL)
    set(G_ATOL 1e-5)
  endif()
  set(golden ${CMAKE_CURRENT_SOURCE_DIR}/golden/${name}.nrrd)
  string(REPLACE ";" "|" args "${G_UNPARSED_ARGUMENTS}")
  add_test(NAME "golden: ${name}"
    COMMAND ${CMAKE_COMMAND} -DTOOL=${BIN}/${tool} "-DARGS=${args}" -DOUTPUT=${WORK}/golden-${name}.nrrd
            -DGOLDEN=${golden} -DCOMPARE=${BIN}/fovea-volume-compare -DRTOL=${G_RTOL} -DATOL=${G_ATOL}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/golden/run_golden.cmake)
  set_tests_properties("golden: ${name}" PROPERTIES LABELS golden)
endfunction()

fovea_golden(phantom_head_16 fovea-phantom head --size 16 --spacing 2 --supersample 2)
fovea_golden(phantom_head_smooth_12x10x8 fovea-phantom head --size 12,10,8 --spacing 1,1.5,2.5 --smooth 0.8)
fovea_golden(phantom_marschner_lobb_12 fovea-phantom marschner-lobb --size 12)
fovea_golden(phantom_cosines_periodic_8x6x5 fovea-phantom cosines --size 8,6,5 --periodic --terms 3 --seed 7)
fovea_golden(phantom_cosines_12 fovea-phantom cosines --size 12 --terms 4 --seed 3 --max-frequency 0.3)
fovea_golden(projection_head_lateral_24x16 fovea-phantom head --project --size 64 --direction 1,0,0 --detector 24,16)
fovea_golden(projection_head_oblique_20 fovea-phantom head --project --size 64 --spacing 1,1,1.5 --direction 1,2,3 --up 0,0,1 --detector 20)

# resample-iso on real data (16 x 16 in-plane to keep the goldens small: that
# also exercises anti-aliased minification), to 2.5 mm slices.
set(CHEST ${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd)
set(PD ${FOVEA_TEST_DATA}/mr_brain_pd_oblique_series.nrrd)
# freq: one r2c and one c2r per axis: chest L = 13 + 13 + 14 = 40, max|b| 3125: 4 eps L max|b| = 0.030;
# PD L = 14 + 14 + 12 = 40, max|b| 812: 0.0077. cubic: double arithmetic, ATOL 1e-6 max|b|.
fovea_golden(resample_chest_freq resample-iso ${CHEST} --spacing 24.375,24.375,2.5 --method freq
             --plan estimate --compress RTOL 0 ATOL 0.030)
fovea_golden(resample_pd_oblique_freq resample-iso ${PD} --spacing 13.75,13.75,2.5 --method freq
             --plan estimate --compress RTOL 0 ATOL 0.0077)
fovea_golden(resample_chest_cubic resample-iso ${CHEST} --spacing 24.375,24.375,2.5 --method cubic
             --plan estimate --compress RTOL 1e-6 ATOL 3e-3)
fovea_golden(resample_pd_oblique_cubic resample-iso ${PD} --spacing 13.75,13.75,2.5 --method cubic
             --plan estimate --compress RTOL 1e-6 ATOL 1e-3)

# fvr-project on the head phantom (made by the fixture below) and on the real head CT.
add_test(NAME "cli fixture: head phantom 32"
  COMMAND ${BIN}/fovea-phantom head --size 32 --spacing 2 -o ${WORK}/head32.nrrd)
set_tests_properties("cli fixture: head phantom 32" PROPERTIES FIXTURES_SETUP head32 LABELS cli)
# 3-D FFT of 48^3 (L 16.8), the slice's 64^2 inverse (12), up to 64 interpolation taps (6): L 35, max|b| 2237:
# 4 eps L max|b| = 0.019.
foreach(interp linear cubic)
  fovea_golden(fvr_head32_oblique_${interp} fvr-project ${WORK}/head32.nrrd --direction 1,2,3 --interp ${interp} --plan estimate
               RTOL 0 ATOL 0.019)
  set_tests_properties("golden: fvr_head32_oblique_${interp}" PROPERTIES FIXTURES_REQUIRED head32)
endforeach()
# The border warning judges the border after --clamp-below and --offset, with advice that fits the data (issue 22
# item 1): an offset that made it far from 0, a CT's padding outside its scan circle, a CT in HU, a border with signal.
file(WRITE ${WORK}/bright-border.nrrd "NRRD0004\ntype: float\ndimension: 3\nsizes: 3 3 3\nencoding: ascii\n\n100 100 100 100 100 100 100 100 100 100 100 100 100 300 100 100 100 100 100 100 100 100 100 100 100 100 100\n")
set(border_cases
  "phantom-offset|${WORK}/head32.nrrd --offset 1024|border averages 1024, far from 0: .* it averages 0 without --offset 1024: drop the offset"
  "mr-offset|${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd --offset 1024|without --offset 1024: drop the offset"
  "chest|${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd|[0-9.]+ % of it lies below -1500 \\(a CT's padding outside its scan circle, e.g. -3024\\): --clamp-below -1024 makes that air, and --offset 1024 makes air 0"
  "chest-offset|${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd --offset 1024|--clamp-below -1024 makes that air\n"
  "ct-head|${FOVEA_TEST_DATA}/ct_head_promed0051.nrrd|[0-9.]+ % of it is CT air in HU \\(about -1024\\): use --offset 1024"
  "signal|${WORK}/bright-border.nrrd|border averages 100, far from 0: .*it holds signal, not background .*: --offset -100 removes its mean")
foreach(case IN LISTS border_cases)
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 args)
  list(GET parts 2 regex)
  separate_arguments(args UNIX_COMMAND "${args}")
  add_test(NAME "fvr-project: border advice fits the data (${name})"
    COMMAND ${BIN}/fvr-project ${args} -o ${WORK}/border-${name}.nrrd --detector 16 --plan estimate)
  set_tests_properties("fvr-project: border advice fits the data (${name})" PROPERTIES FIXTURES_REQUIRED head32 LABELS "cli;realdata"
    PASS_REGULAR_EXPRESSION "${regex}")
endforeach()
add_test(NAME "fvr-project: no border warning once the padding is air and air is 0"
  COMMAND ${BIN}/fvr-project ${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd --clamp-below -1024 --offset 1024 -o ${WORK}/border-clean.nrrd
          --detector 16 --plan estimate)
set_tests_properties("fvr-project: no border warning once the padding is air and air is 0" PROPERTIES LABELS "cli;realdata"
  FAIL_REGULAR_EXPRESSION "warning")
# Turntable keys in numeric order in the header (issue 22 item 9): zero-padded view indices.
add_test(NAME "fvr-project: a turntable's view keys are in numeric order"
  COMMAND sh -c "\"${BIN}/fvr-project\" \"${WORK}/head32.nrrd\" -o \"${WORK}/turntable12.nrrd\" --views 12 --detector 8 --plan estimate --quiet && grep -ao 'fovea_view_[0-9]*' \"${WORK}/turntable12.nrrd\" | tr '\\n' ' '")
set_tests_properties("fvr-project: a turntable's view keys are in numeric order" PROPERTIES FIXTURES_REQUIRED head32 LABELS cli
  PASS_REGULAR_EXPRESSION "fovea_view_00 fovea_view_01 fovea_view_02 fovea_view_03 fovea_view_04 fovea_view_05 fovea_view_06 fovea_view_07 fovea_view_08 fovea_view_09 fovea_view_10 fovea_view_11 ")
fovea_golden(fvr_head32_raysum_turntable4 fvr-project ${WORK}/head32.nrrd --method raysum --views 4 --detector 40,30)
set_tests_properties("golden: fvr_head32_raysum_turntable4" PROPERTIES FIXTURES_REQUIRED head32)
# 3-D FFT of 384 x 384 x 162 (L 24.5), the 96^2 slice (13.2), 64 taps (6): L 43.7, max|b| 221059: 2.3.
fovea_golden(fvr_ct_head_lateral_64 fvr-project ${FOVEA_TEST_DATA}/ct_head_promed0051.nrrd --view 90,0 --offset 1024
             --detector 64 --pixel 6 --plan estimate --compress RTOL 0 ATOL 2.3)

add_test(NAME "wavelet-preview: progressive levels, stream prefixes and the fvr-project image"
  COMMAND ${CMAKE_COMMAND} -DWP=${BIN}/wavelet-preview -DFVR=${BIN}/fvr-project -DCOMPARE=${BIN}/fovea-volume-compare
          -DWORK=${WORK} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_wavelet_preview.cmake)
set_tests_properties("wavelet-preview: progressive levels, stream prefixes and the fvr-project image" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli)
add_test(NAME "wavelet-preview: level 0 is fvr-project's image on the same options (defaults, odd detectors, more levels)"
  COMMAND ${CMAKE_COMMAND} -DWP=${BIN}/wavelet-preview -DFVR=${BIN}/fvr-project -DCOMPARE=${BIN}/fovea-volume-compare
          -DWORK=${WORK} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_wavelet_equals_fvr.cmake)
set_tests_properties("wavelet-preview: level 0 is fvr-project's image on the same options (defaults, odd detectors, more levels)"
  PROPERTIES FIXTURES_REQUIRED head32 LABELS cli)
# The coarse levels against what they must be (tests/cli/wavelet_levels.py): haar's are the block means of
# fvr-project's image, bspline2's are bilinear between nodes 2^j apart; each coarser level is farther from L0.
fovea_python_check("wavelet-preview: coarse levels are haar block means and bspline2 bilinear images of fvr-project's" wavelet_levels.py ${WORK}/wavelet-levels cli)
# Fewer levels than the default is said, in one line and in the report (issue 22 item 8): the oblique EPI's slice
# grid is too small for bspline2's 41-tap filters at 3 levels.
add_test(NAME "wavelet-preview: says when the default 3 levels do not fit"
  COMMAND sh -c "\"${BIN}/wavelet-preview\" \"${FOVEA_TEST_DATA}/mr_epi_oblique_aniso_vox.nrrd\" -o \"${WORK}/epi-levels.nrrd\" --plan estimate --report - 2>&1")
set_tests_properties("wavelet-preview: says when the default 3 levels do not fit" PROPERTIES LABELS "cli;realdata"
  PASS_REGULAR_EXPRESSION "\"levels\": 2,.*\"levels_requested\": \"default \\(3\\)\".*2 levels instead of the default 3: bspline2's 41-tap analysis filters need slice-grid sides of at least 164")
# Decoding: 2-D FFTs of the band and slice grids (L at most 26), max|b| 2147: 4 eps L max|b| = 0.013.
fovea_golden(wavelet_head32_bspline2_L2 wavelet-preview --decode ${CMAKE_CURRENT_SOURCE_DIR}/golden/wavelet_head32.fws --level 2
             RTOL 0 ATOL 0.013)

# --- Bad input: exit 1 (or 2 for usage), one line on stderr, nothing lost ---
set(NRRD_HEAD "NRRD0004\ntype: float\ndimension: 3\nencoding: raw\nendian: little\n")
file(WRITE ${BAD}/garbage.nrrd "this is not a volume\n")
file(WRITE ${BAD}/garbage.mha "ObjectType = Nonsense\nNDims = banana\n")
file(WRITE ${BAD}/truncated.nrrd "${NRRD_HEAD}sizes: 4 4 4\n\n0123456789")
file(WRITE ${BAD}/truncated.mha "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n0123")
file(WRITE ${BAD}/zero-axis.nrrd "${NRRD_HEAD}sizes: 4 0 4\n\n")
file(WRITE ${BAD}/zero-axis.mha "ObjectType = Image\nNDims = 3\nDimSize = 4 0 4\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n")
file(WRITE ${BAD}/complex.nrrd "NRRD0004\ntype: float\ndimension: 4\nsizes: 2 2 2 2\nkinds: complex domain domain domain\nencoding: raw\nendian: little\n\n")
file(APPEND ${BAD}/complex.nrrd "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef")
file(WRITE ${BAD}/vector.mha "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementNumberOfChannels = 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n012345678901234567890123")
file(WRITE ${BAD}/no-extension "NRRD0004\n")
file(MAKE_DIRECTORY ${BAD}/a-folder.nrrd)

# fovea_expect_failure(NAME CODE REGEX [INPUT file] [OUTPUT file] COMMAND tool args...)
function(fovea_expect_failure name code regex)
  cmake_parse_arguments(F "" "INPUT;OUTPUT" "COMMAND" ${ARGN})
  # Each case writes into its own folder: parallel cases must not see each other's temporary files.
  set(own ${WORK}/fail-${name})
  file(MAKE_DIRECTORY ${own})
  list(TRANSFORM F_COMMAND REPLACE "^${OUT}$" "${own}/out.nrrd")
  if(F_OUTPUT STREQUAL OUT)
    set(F_OUTPUT ${own}/out.nrrd)
  endif()
  list(GET F_COMMAND 0 tool)
  list(REMOVE_AT F_COMMAND 0)
  string(REPLACE ";" "|" command "${BIN}/${tool};${F_COMMAND}")
  set(extra)
  if(F_INPUT)
    list(APPEND extra -DINPUT=${F_INPUT})
  endif()
  if(F_OUTPUT)
    list(APPEND extra -DOUTPUT=${F_OUTPUT})
  endif()
  add_test(NAME "bad input: ${name}"
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=${command}" -DEXPECT_CODE=${code} "-DEXPECT_MESSAGE=${regex}" ${extra}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
  set_tests_properties("bad input: ${name}" PROPERTIES LABELS cli FIXTURES_REQUIRED cli_input)
endfunction()

# A valid input made by a tool: the fixture for the output-equals-input cases.
add_test(NAME "cli fixture: input volume"
  COMMAND ${BIN}/fovea-phantom marschner-lobb --size 6 -o ${WORK}/input.nrrd)
set_tests_properties("cli fixture: input volume" PROPERTIES FIXTURES_SETUP cli_input LABELS cli)

set(OUT ${WORK}/out.nrrd)
fovea_expect_failure(missing-file 1 "^fovea-volume-convert: .*/nothing.nrrd: no such file$"
  OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/nothing.nrrd -o ${OUT})
fovea_expect_failure(unreadable-folder 1 "a-folder.nrrd: a folder with no DICOM images \\(fovea reads a folder as one DICOM series\\)$"
  OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/a-folder.nrrd -o ${OUT})
fovea_expect_failure(unknown-format 1 "no-extension: not a NRRD, MetaImage or NIfTI volume"
  INPUT ${BAD}/no-extension OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/no-extension -o ${OUT})
# Found by fuzzing: a damaged .nhdr with "DICM" in it made ITK's factory try GDCM, whose assertion aborted the
# process (exit 134); only the reader the name asks for may look at it.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/volume_header/found-gdcm-abort fuzz_gdcm_abort OFFSET 1)
file(WRITE ${BAD}/dicm-inside.nhdr "${fuzz_gdcm_abort}")
fovea_expect_failure(damaged-nhdr-with-dicm 1 "dicm-inside.nhdr: unreadable header: "
  INPUT ${BAD}/dicm-inside.nhdr COMMAND fovea-volume-info ${BAD}/dicm-inside.nhdr)
fovea_expect_failure(garbage-nrrd-header 1 "garbage.nrrd: not a NRRD, MetaImage or NIfTI volume"
  INPUT ${BAD}/garbage.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/garbage.nrrd -o ${OUT})
fovea_expect_failure(garbage-mha-header 1 "garbage.mha: unreadable header: MetaImage NDims must be positive integers$"
  INPUT ${BAD}/garbage.mha OUTPUT ${OUT} COMMAND fovea-volume-info ${BAD}/garbage.mha)
fovea_expect_failure(truncated-nrrd 1 "truncated.nrrd: truncated sample data: 10 of 256 bytes$"
  INPUT ${BAD}/truncated.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/truncated.nrrd -o ${OUT})
# The declared size against the memory budget, before anything is allocated for it (volume-info too).
fovea_expect_failure(volume-info-max-memory 1 "input.nrrd: the header declares .* MiB of samples \\(as float\\), more than .* MiB \\(--max-memory; by default this machine's memory\\)$"
  INPUT ${WORK}/input.nrrd COMMAND fovea-volume-info ${WORK}/input.nrrd --max-memory 100)
fovea_expect_failure(truncated-mha 1 "truncated.mha: truncated sample data: 4 of 256 bytes$"
  INPUT ${BAD}/truncated.mha OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/truncated.mha -o ${OUT})
fovea_expect_failure(zero-size-axis-nrrd 1 "zero-axis.nrrd: unreadable header: axis 1 size is zero"
  INPUT ${BAD}/zero-axis.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/zero-axis.nrrd -o ${OUT})
fovea_expect_failure(zero-size-axis-mha 1 "zero-axis.mha: bad geometry: axis 1 has size 0$"
  INPUT ${BAD}/zero-axis.mha OUTPUT ${OUT} COMMAND fovea-volume-info ${BAD}/zero-axis.mha)
fovea_expect_failure(complex-pixels 1 "complex.nrrd: unsupported pixel type complex"
  INPUT ${BAD}/complex.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/complex.nrrd -o ${OUT})
fovea_expect_failure(vector-pixels 1 "vector.mha: a volume of 3-component vectors .*--component 0\\|1\\|2\\|magnitude"
  INPUT ${BAD}/vector.mha OUTPUT ${OUT} COMMAND resample-iso ${BAD}/vector.mha -o ${OUT} --spacing 1)
file(WRITE ${BAD}/four-channels.mha "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementNumberOfChannels = 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n01234567890123456789012345678901")
fovea_expect_failure(four-channel-pixels 1 "four-channels.mha: unsupported pixel type vector with 4 components \\(fovea reads scalar volumes and 3-component vectors\\)$"
  INPUT ${BAD}/four-channels.mha OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/four-channels.mha -o ${OUT})
fovea_expect_failure(output-equals-input 1 "input.nrrd: output is the same file as input .*refusing to overwrite an input$"
  INPUT ${WORK}/input.nrrd OUTPUT ${WORK}/input.nrrd COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${WORK}/input.nrrd)
fovea_expect_failure(output-equals-input-other-spelling 1 "output is the same file as input"
  INPUT ${WORK}/input.nrrd OUTPUT ${WORK}/input.nrrd COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${WORK}/./input.nrrd --type int16)
fovea_expect_failure(output-folder-missing 1 "out.nrrd: output folder .*/no-such-folder does not exist$"
  INPUT ${WORK}/input.nrrd COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${WORK}/no-such-folder/out.nrrd)
fovea_expect_failure(phantom-output-folder-missing 1 "output folder .* does not exist$"
  COMMAND fovea-phantom head --size 8 -o ${WORK}/no-such-folder/head.nrrd)
file(WRITE ${WORK}/a-file-not-a-folder "text\n")
fovea_expect_failure(output-folder-is-a-file 1 "out.nrrd: output folder .*/a-file-not-a-folder is a file$"
  INPUT ${WORK}/input.nrrd COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${WORK}/a-file-not-a-folder/out.nrrd)
file(WRITE ${BAD}/nan.nrrd "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 3\nencoding: ascii\n\n1 2 3 4 5 nan 7 8 9 10 inf 12\n")
# One NaN/Inf policy in every tool (--nan error|zero|propagate): the same refusal, naming the count and first index.
set(NAN_REFUSED "nan.nrrd: 2 NaN/Inf samples \\(first at index 1,0,1\\); --nan zero replaces them, --nan propagate keeps them$")
fovea_expect_failure(nan-input 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd OUTPUT ${OUT} COMMAND resample-iso ${BAD}/nan.nrrd -o ${OUT} --spacing 1,1,0.5)
fovea_expect_failure(nan-input-fvr-project 1 "${NAN_REFUSED}" INPUT ${BAD}/nan.nrrd OUTPUT ${OUT} COMMAND fvr-project ${BAD}/nan.nrrd -o ${OUT})
fovea_expect_failure(nan-input-wavelet-preview 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd COMMAND wavelet-preview ${BAD}/nan.nrrd -o ${WORK}/fail-nan-input-wavelet-preview/w.nrrd)
fovea_expect_failure(nan-input-check-image 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd OUTPUT ${OUT} COMMAND fovea-check-image ${BAD}/nan.nrrd --reference ${BAD}/nan.nrrd -o ${OUT})
# volume-convert and check-image have the shared options too (issue 22 item 7): --nan (a converter keeps NaN/Inf by
# default), --max-memory from the header before any data is read, --reference marked required in --help.
fovea_expect_failure(nan-input-volume-info 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd COMMAND fovea-volume-info ${BAD}/nan.nrrd --nan error)
fovea_expect_failure(nan-input-volume-convert 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${BAD}/nan.nrrd -o ${OUT} --nan error)
add_test(NAME "volume-convert keeps NaN/Inf by default and replaces them with --nan zero"
  COMMAND sh -c "set -e; \"${BIN}/fovea-volume-convert\" \"${BAD}/nan.nrrd\" -o \"${WORK}/nan-kept.mha\"; \
\"${BIN}/fovea-volume-info\" \"${WORK}/nan-kept.mha\" | grep -q '(2 NaN/Inf samples)'; \
\"${BIN}/fovea-volume-convert\" \"${BAD}/nan.nrrd\" -o \"${WORK}/nan-zeroed.mha\" --nan zero --quiet; \
\"${BIN}/fovea-volume-info\" \"${WORK}/nan-zeroed.mha\" | grep -q '^range: *0 .. 12$'")
set_tests_properties("volume-convert keeps NaN/Inf by default and replaces them with --nan zero" PROPERTIES LABELS cli)
fovea_expect_failure(volume-convert-over-budget 1 "ct_chest_ctchest4.nrrd: estimated peak memory [0-9]+ MiB exceeds --max-memory 1 MiB$"
  OUTPUT ${OUT} COMMAND fovea-volume-convert ${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd -o ${OUT} --max-memory 1M)
add_test(NAME "check-image: --help marks --reference as required" COMMAND ${BIN}/fovea-check-image --help)
set_tests_properties("check-image: --help marks --reference as required" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "--reference REF REQUIRED")
add_test(NAME "fvr-project: --nan zero replaces NaN/Inf with a warning"
  COMMAND ${BIN}/fvr-project ${BAD}/nan.nrrd --nan zero -o ${WORK}/nan-zero-projection.nrrd)
set_tests_properties("fvr-project: --nan zero replaces NaN/Inf with a warning" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "2 NaN/Inf samples \\(first at index 1,0,1\\) replaced by 0")
fovea_expect_failure(fvr-up-parallel-to-direction 2 "--direction/--view/--up/--detector/--pixel: "
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND fvr-project ${WORK}/input.nrrd -o ${OUT} --direction 0,0,1 --up 0,0,2)
fovea_expect_failure(fvr-direction-and-view 2 "--direction and --view: give one of them"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND fvr-project ${WORK}/input.nrrd -o ${OUT} --direction 0,0,1 --view 10,0)
# The spectrum cache: made once, then refused for other parameters, other data, or garbage.
add_test(NAME "cli fixture: spectrum cache"
  COMMAND ${CMAKE_COMMAND} -DFVR=${BIN}/fvr-project -DCOMPARE=${BIN}/fovea-volume-compare -DWORK=${WORK}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_spectrum_cache.cmake)
set_tests_properties("cli fixture: spectrum cache" PROPERTIES FIXTURES_SETUP spectrum_cache FIXTURES_REQUIRED head32 LABELS cli)
file(WRITE ${BAD}/garbage.spec "FOVEA-SPECTRUM 0\n{}\n")
fovea_expect_failure(spectrum-cache-other-parameters 1 "head32.spec: spectrum cache was made with other parameters"
  INPUT ${WORK}/head32.spec OUTPUT ${OUT} COMMAND fvr-project ${WORK}/head32.nrrd -o ${OUT} --spectrum-cache ${WORK}/head32.spec --pad 0.3)
fovea_expect_failure(spectrum-cache-other-data 1 "head32.spec: spectrum cache was made from other data"
  INPUT ${WORK}/head32.spec OUTPUT ${OUT} COMMAND fvr-project ${WORK}/input.nrrd -o ${OUT} --spectrum-cache ${WORK}/head32.spec --quiet)
fovea_expect_failure(spectrum-cache-garbage 1 "garbage.spec: not a fovea spectrum cache \\(bad magic\\)$"
  INPUT ${BAD}/garbage.spec OUTPUT ${OUT} COMMAND fvr-project ${WORK}/input.nrrd -o ${OUT} --spectrum-cache ${BAD}/garbage.spec --quiet)
foreach(case spectrum-cache-other-parameters spectrum-cache-other-data)
  set_tests_properties("bad input: ${case}" PROPERTIES FIXTURES_REQUIRED "cli_input;head32;spectrum_cache")
endforeach()
file(WRITE ${BAD}/short.fws "FOVEAWS1")
fovea_expect_failure(wavelet-stream-truncated-header 1 "short.fws: truncated stream header \\(8 bytes\\)$"
  INPUT ${BAD}/short.fws OUTPUT ${OUT} COMMAND wavelet-preview --decode ${BAD}/short.fws -o ${OUT})
fovea_expect_failure(wavelet-stream-bad-magic 1 "garbage.nrrd: not a fovea wavelet stream \\(bad magic\\)$"
  INPUT ${BAD}/garbage.nrrd OUTPUT ${OUT} COMMAND wavelet-preview --decode ${BAD}/garbage.nrrd -o ${OUT})
fovea_expect_failure(wavelet-too-many-levels 2 "--levels: 9 levels need longer sides"
  OUTPUT ${OUT} COMMAND wavelet-preview ${WORK}/head32.nrrd -o ${OUT} --levels 9)
set_tests_properties("bad input: wavelet-too-many-levels" PROPERTIES FIXTURES_REQUIRED "cli_input;head32")
# Usage errors: exit 2.
fovea_expect_failure(resample-two-grid-options 2 "give at most one of spacing, factor, size and like"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --spacing 1 --factor 2)
fovea_expect_failure(resample-forced-fftw-on-odd-grid 2 "--fft fftw: the output grid .* is not an FFT grid"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --factor 1.37 --fft fftw)
fovea_expect_failure(resample-window-needs-freq 2 "--window applies to --method freq \\(add --method freq\\)"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --factor 1,1,2 --window none)
fovea_expect_failure(resample-bad-slice-thickness 2 "--slice-thickness: 'thin' is not auto, estimate or a thickness in mm >= 0"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --factor 1,1,2 --slice-thickness thin)
fovea_expect_failure(resample-like-rotated 1 "pd_oblique_series.nrrd: its grid's axes point other ways than the input's; .* use rotate-scaled --reference "
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --like ${PD})
fovea_expect_failure(unknown-option 2 "^fovea-volume-convert: .*--speling.*\\(see --help\\)$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${OUT} --speling 3)
fovea_expect_failure(bad-pixel-type 2 "--type: expected one of input, float, double"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${OUT} --type complex)
fovea_expect_failure(bad-list-length 2 "--spacing: expected 1 or 3 values, got 2"
  OUTPUT ${OUT} COMMAND fovea-phantom head --spacing 1,2 -o ${OUT})
fovea_expect_failure(unknown-output-format 2 "out.jpg: unknown output format '.jpg'"
  OUTPUT ${WORK}/out.jpg COMMAND fovea-phantom head --size 8 --project -o ${WORK}/out.jpg)
fovea_expect_failure(projection-of-non-head 2 "--project: exact projections exist for the head phantom only"
  OUTPUT ${OUT} COMMAND fovea-phantom cosines --project -o ${OUT})
fovea_expect_failure(cosines-above-nyquist 2 "--max-frequency"
  OUTPUT ${OUT} COMMAND fovea-phantom cosines --max-frequency 0.5 -o ${OUT})
fovea_expect_failure(missing-output 2 "output is required"
  COMMAND fovea-phantom head --size 8)
fovea_expect_failure(report-and-output-on-stdout 2 "--report: cannot share stdout"
  COMMAND fovea-phantom head --size 8 -o - --report -)

# --- volume-convert keeps the input's pixel type (issue 22): int32, int16 and uint8 (made from the real CT with
# --type) convert between MetaImage and NRRD without --type into the same type, bit for bit; --type still rules.
foreach(type int32 int16 uint8)
  add_test(NAME "volume-convert keeps a ${type} input's pixel type without --type"
    COMMAND sh -c "set -e; \"${BIN}/fovea-volume-convert\" \"${FOVEA_TEST_DATA}/ct_chest_ctchest4.mha\" -o \"${WORK}/keep-${type}.mha\" --type ${type} --quiet; \
\"${BIN}/fovea-volume-convert\" \"${WORK}/keep-${type}.mha\" -o \"${WORK}/keep-${type}.nrrd\"; \
\"${BIN}/fovea-volume-info\" \"${WORK}/keep-${type}.nrrd\" | grep -q '^pixel type: *${type}$'; \
\"${BIN}/fovea-volume-compare\" \"${WORK}/keep-${type}.nrrd\" \"${WORK}/keep-${type}.mha\" --rtol 0 --atol 0 > /dev/null; \
\"${BIN}/fovea-volume-convert\" \"${WORK}/keep-${type}.mha\" -o \"${WORK}/keep-${type}-float.nrrd\" --type float; \
\"${BIN}/fovea-volume-info\" \"${WORK}/keep-${type}-float.nrrd\" | grep -q '^pixel type: *float$'; echo checked")
  set_tests_properties("volume-convert keeps a ${type} input's pixel type without --type" PROPERTIES LABELS "cli;realdata"
    PASS_REGULAR_EXPRESSION "checked")
endforeach()

# --- Messages that follow the conventions (issue 22 item 6): bad input names its file and exits 1; a typo'd
# option or command is named with the closest one; ITK's text never reaches the user.
fovea_expect_failure(resample-like-other-direction 1
  "ct_head_promed0051.nrrd: its grid's axes point other ways than the input's; resample-iso resamples along the input's index axes and cannot rotate: use rotate-scaled --reference .*/ct_head_promed0051.nrrd$"
  OUTPUT ${OUT} COMMAND resample-iso ${FOVEA_TEST_DATA}/mr_brain_pd_oblique_series.nrrd -o ${OUT} --like ${FOVEA_TEST_DATA}/ct_head_promed0051.nrrd)
file(WRITE ${BAD}/composite.h5 "HDF5 signature would be here\n")
fovea_expect_failure(transform-h5 1
  "composite.h5: unsupported transform file type '.h5': fovea reads ITK text transforms \\(.tfm, .txt\\); convert others, e.g. ANTs' ConvertTransformFile 3 IN OUT.txt or SimpleITK's ReadTransform and WriteTransform$"
  INPUT ${BAD}/composite.h5 OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${BAD}/composite.h5)
fovea_expect_failure(typo-suggests-option 2 "^resample-iso: unknown option '--spacnig' \\(did you mean --spacing\\?\\) \\(see --help\\)$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --spacnig 1)
fovea_expect_failure(typo-suggests-pipeline-option 2 "^fovea-pipeline: unknown option '--dryrun' \\(did you mean --dry-run\\?\\) \\(see --help\\)$"
  COMMAND fovea-pipeline run xray-preview --dryrun)
fovea_expect_failure(typo-suggests-command 2 "^fovea-pipeline: unknown command 'rn' \\(did you mean run\\?\\); the commands are run, export, schema \\(see --help\\)$"
  COMMAND fovea-pipeline rn)
fovea_expect_failure(unexpected-arguments 2 "^resample-iso: unexpected arguments 'extra1 extra2' \\(see --help\\)$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --spacing 1 extra1 extra2)

# Start-up (issue 22 item 10): tools that can write images load OpenImageIO (about 240 libraries) only when they
# write one; --version and volume outputs never load it; an image output does.
# (Sanitized builds link the writer in: tools/image_io/CMakeLists.txt.)
if(NOT FOVEA_SANITIZE)
foreach(tool fvr-project wavelet-preview gradient-shade fovea-check-image fovea-phantom fovea-pipeline)
  add_test(NAME "start-up: ${tool} --version does not load OpenImageIO"
    COMMAND sh -c "LD_DEBUG=libs \"${BIN}/${tool}\" --version 2>&1")
  set_tests_properties("start-up: ${tool} --version does not load OpenImageIO" PROPERTIES LABELS cli
    FAIL_REGULAR_EXPRESSION "libOpenImageIO" PASS_REGULAR_EXPRESSION "\\(fovea\\)")
endforeach()
add_test(NAME "start-up: an image output loads the image writer"
  COMMAND sh -c "LD_DEBUG=libs \"${BIN}/fovea-phantom\" head --size 8 --project -o \"${WORK}/startup.png\" 2>&1")
set_tests_properties("start-up: an image output loads the image writer" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "calling init: [^\n]*libfovea_image_writer.so")
endif()

# --- Pipes: '-' reads stdin and writes stdout as NRRD ---
foreach(volume mr_epi_oblique_aniso_vox.mha mr_brain_pd_oblique_series.nrrd)
  add_test(NAME "pipe: volume-convert - -o - keeps ${volume}"
    COMMAND sh -c "\"${BIN}/fovea-volume-convert\" - -o - --type int16 < \"${FOVEA_TEST_DATA}/${volume}\" > \"${WORK}/piped-${volume}.nrrd\" && \"${BIN}/fovea-volume-compare\" \"${WORK}/piped-${volume}.nrrd\" \"${FOVEA_TEST_DATA}/${volume}\" --rtol 0 --atol 0")
  set_tests_properties("pipe: volume-convert - -o - keeps ${volume}" PROPERTIES LABELS "cli;realdata")
endforeach()
add_test(NAME "pipe: phantom to volume-info"
  COMMAND sh -c "\"${BIN}/fovea-phantom\" marschner-lobb --size 9,8,7 -o - | \"${BIN}/fovea-volume-info\" - --json")
set_tests_properties("pipe: phantom to volume-info" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "\"size\": \\[[ \n]*9,[ \n]*8,[ \n]*7[ \n]*\\]")

# --nan zero must give exactly what the same volume with 0 written in place of NaN/Inf gives; --nan
# propagate must not (its NaN spread into the output: fovea-volume-compare exits 3, different).
file(WRITE ${BAD}/nan-as-zero.nrrd "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 3\nencoding: ascii\n\n1 2 3 4 5 0 7 8 9 10 0 12\n")
foreach(case "resample-iso|--method|linear|--spacing|1,1,0.5" "fvr-project|--detector|8|--plan|estimate"
             "rotate-scaled|--rotate|0,0,30|--method|cubic")
  string(REPLACE "|" ";" args "${case}")
  list(GET args 0 tool)
  list(REMOVE_AT args 0)
  string(REPLACE ";" " " args "${args}")
  set(n ${WORK}/nan-${tool})
  add_test(NAME "${tool}: --nan zero equals the input with 0 in place of NaN/Inf, --nan propagate does not"
    COMMAND sh -c "\"${BIN}/${tool}\" \"${BAD}/nan.nrrd\" -o ${n}-zero.nrrd --nan zero ${args} --quiet && \
\"${BIN}/${tool}\" \"${BAD}/nan-as-zero.nrrd\" -o ${n}-ref.nrrd ${args} --quiet && \
\"${BIN}/fovea-volume-compare\" ${n}-zero.nrrd ${n}-ref.nrrd --rtol 0 --atol 0 --ignore-metadata && \
\"${BIN}/${tool}\" \"${BAD}/nan.nrrd\" -o ${n}-propagate.nrrd --nan propagate ${args} --quiet && \
{ \"${BIN}/fovea-volume-compare\" ${n}-propagate.nrrd ${n}-ref.nrrd --ignore-metadata; test $? -eq 3; }")
  set_tests_properties("${tool}: --nan zero equals the input with 0 in place of NaN/Inf, --nan propagate does not"
    PROPERTIES LABELS cli)
endforeach()
add_test(NAME "resample: int16 output of a CT, clamped to the input range"
  COMMAND sh -c "\"${BIN}/resample-iso\" \"${CHEST}\" -o - --spacing 6,6,2 --type int16 --clamp | \"${BIN}/fovea-volume-info\" -")
set_tests_properties("resample: int16 output of a CT, clamped to the input range" PROPERTIES LABELS "cli;realdata"
  PASS_REGULAR_EXPRESSION "pixel type:  int16\n.*range: +-3024 \\.\\. [0-9]+\n")
add_test(NAME "resample: uint8 output warns how many samples were clamped"
  COMMAND ${BIN}/resample-iso ${CHEST} -o ${WORK}/chest-u8.nrrd --spacing 12,12,5 --type uint8)
set_tests_properties("resample: uint8 output warns how many samples were clamped" PROPERTIES LABELS "cli;realdata"
  PASS_REGULAR_EXPRESSION "warning: .*chest-u8.nrrd: [0-9]+ of [0-9]+ samples were outside the uint8 range")
add_test(NAME "resample: periodic boundary on a CT with a strong end-to-end step warns"
  COMMAND ${BIN}/resample-iso ${CHEST} -o ${WORK}/chest-periodic.nrrd --spacing 12,12,5 --boundary periodic)
set_tests_properties("resample: periodic boundary on a CT with a strong end-to-end step warns" PROPERTIES LABELS "cli;realdata"
  PASS_REGULAR_EXPRESSION "warning: axis 2: its first and last samples differ by [0-9.e+]+x the typical neighbour step")

# --- Reports and the common options ---
add_test(NAME "report: phantom --report has parameters, geometry, stages, peak memory"
  COMMAND ${CMAKE_COMMAND} -DPHANTOM=${BIN}/fovea-phantom -DWORK=${WORK} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_report.cmake)
set_tests_properties("report: phantom --report has parameters, geometry, stages, peak memory" PROPERTIES LABELS cli)
add_test(NAME "cli: --version" COMMAND ${BIN}/fovea-volume-info --version)
set_tests_properties("cli: --version" PROPERTIES LABELS cli PASS_REGULAR_EXPRESSION "^fovea-volume-info \\(fovea\\) [0-9]+\\.[0-9]+\\.[0-9]+, commit ([0-9a-f]+(-dirty)?|unknown)\n")
add_test(NAME "cli: --help lists the declared parameters" COMMAND ${BIN}/fovea-phantom --help)
set_tests_properties("cli: --help lists the declared parameters" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "--supersample K.*--max-frequency.*--window LEVEL,WIDTH.*--threads.*--report")

# Nothing lost: SIGKILL mid-write, and writes past a file-size limit, for a tool and a pipeline batch.
add_test(NAME "nothing lost: SIGKILL mid-write and ulimit -f (tool and batch)"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/nothing_lost.sh ${BIN} ${WORK}/nothing-lost ${PROJECT_SOURCE_DIR}/pipelines)
set_tests_properties("nothing lost: SIGKILL mid-write and ulimit -f (tool and batch)" PROPERTIES LABELS cli)

# A path behind a folder the user may not enter: the message names the permission, not a missing file.
add_test(NAME "bad input: unreachable input and output folders (permission denied)"
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/unreachable_paths.sh ${BIN} ${WORK}/unreachable ${PROJECT_SOURCE_DIR}/pipelines)
set_tests_properties("bad input: unreachable input and output folders (permission denied)" PROPERTIES LABELS cli
  SKIP_RETURN_CODE 77 RESOURCE_LOCK uid-54321)

# NRRD headers refused before ITK sees them (teem leaks on these error paths; found by fuzzing).
file(WRITE ${BAD}/kinds-first.nrrd "NRRD0004\nkinds: domain domain domain\ntype: float\ndimension: 3\nsizes: 1 1 1\nencoding: ascii\n\n1\n")
fovea_expect_failure(nrrd-per-axis-field-before-dimension 1 "kinds-first.nrrd: unreadable header: NRRD header: per-axis field \"kinds\" before \"dimension\"$"
  INPUT ${BAD}/kinds-first.nrrd COMMAND fovea-volume-info ${BAD}/kinds-first.nrrd)

# MetaImage headers refused before MetaIO (its fixed 255-byte field buffers abort on longer lines; found by fuzzing).
string(REPEAT "x" 300 LONG_VALUE)
file(WRITE ${BAD}/long-line.mha "ObjectType = Image\nNDims = 3\nName = ${LONG_VALUE}\nDimSize = 1 1 1\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n")
fovea_expect_failure(metaimage-long-header-line 1 "long-line.mha: unreadable header: MetaImage header line 3 is longer than 250 characters$"
  INPUT ${BAD}/long-line.mha COMMAND fovea-volume-info ${BAD}/long-line.mha)
file(WRITE ${BAD}/pattern.mha "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_FLOAT\nElementDataFile = slice%03d.raw 1 100000000 1 2\n")
fovea_expect_failure(metaimage-file-pattern 1 "pattern.mha: unreadable header: MetaImage ElementDataFile patterns and lists are not supported"
  INPUT ${BAD}/pattern.mha COMMAND fovea-volume-info ${BAD}/pattern.mha)
file(WRITE ${BAD}/ndims.mha "ObjectType = Image\nNDims = = -1 -1 -1\nDimSize = 2 2 2\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n")
fovea_expect_failure(metaimage-bad-ndims 1 "ndims.mha: unreadable header: MetaImage NDims must be positive integers$"
  INPUT ${BAD}/ndims.mha COMMAND fovea-volume-info ${BAD}/ndims.mha)
file(WRITE ${BAD}/ndims-mismatch.mha "ObjectType = Image\nNDims = 1\nDimSize = 3 3 3\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n")
fovea_expect_failure(metaimage-ndims-dimsize-mismatch 1 "ndims-mismatch.mha: unreadable header: MetaImage DimSize has 3 sizes for NDims = 1$"
  INPUT ${BAD}/ndims-mismatch.mha COMMAND fovea-volume-info ${BAD}/ndims-mismatch.mha)
# MetaIO also takes ':' as the key/value separator and copies CenterOfRotation's NDims values into a
# 10-element member: "NDims: 60" escaped the '='-only check and overwrote the heap (found by fuzzing).
# fovea's strict MetaImage header parser (tools/volume_io/metaimage_header.hpp) refuses such lines.
string(REPEAT " 1234.5" 20 TWENTY_NUMBERS)
file(WRITE ${BAD}/colon-ndims.mha "ObjectType = Image\nNDims: 60\nCenterOfRotation =${TWENTY_NUMBERS}\n${TWENTY_NUMBERS}\n${TWENTY_NUMBERS}\nDimSize = 2 2 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nabcd")
fovea_expect_failure(metaimage-colon-separator 1 "colon-ndims.mha: unreadable header: MetaImage header line 2 is not .Key = value.$"
  INPUT ${BAD}/colon-ndims.mha COMMAND fovea-volume-info ${BAD}/colon-ndims.mha)
file(WRITE ${BAD}/center-count.mha "ObjectType = Image\nNDims = 3\nCenterOfRotation = 0 0 0 0\nDimSize = 2 2 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nabcd")
fovea_expect_failure(metaimage-array-count 1 "center-count.mha: unreadable header: MetaImage CenterOfRotation must be 3 finite numbers .NDims = 3.$"
  INPUT ${BAD}/center-count.mha COMMAND fovea-volume-info ${BAD}/center-count.mha)
# A "Parameters:" line right under a CompositeTransform (before any component): ITK passes it to the empty
# composite, whose SetParameters dereferences nothing (SEGV, found by fuzzing); refused before ITK reads it.
file(WRITE ${BAD}/composite-params.tfm "#Insight Transform File V1.0\n#Transform 0\nTransform: CompositeTransform_double_3_3\nParameters:\nFixedParameters:\n")
fovea_expect_failure(transform-composite-own-parameters 1 "composite-params.tfm: not a readable ITK transform file: CompositeTransform has no parameters of its own \\(line 4\\)$"
  INPUT ${BAD}/composite-params.tfm OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd --transform ${BAD}/composite-params.tfm -o ${OUT})

# --- resample-iso --method auto (docs/methods.md 4.2) ---
# R5's kind of input (cosines at other frequencies in-plane than through-plane): the misfit check rejects the
# spectrum model, and the default is then bit-identical to the sinc interpolator.
add_test(NAME "resample: auto falls back to sinc where the in-plane spectrum does not describe the slices"
  COMMAND sh -c "\"${BIN}/fovea-phantom\" cosines --size 64,64,16 --spacing 0.8,0.8,3 --terms 8 --max-frequency 0.45 -o \"${WORK}/auto-cos.nrrd\" && \"${BIN}/resample-iso\" \"${WORK}/auto-cos.nrrd\" -o \"${WORK}/auto-cos-auto.nrrd\" --report \"${WORK}/auto-cos.json\" && \"${BIN}/resample-iso\" \"${WORK}/auto-cos.nrrd\" -o \"${WORK}/auto-cos-sinc.nrrd\" --method freq --window none && \"${BIN}/fovea-volume-compare\" \"${WORK}/auto-cos-auto.nrrd\" \"${WORK}/auto-cos-sinc.nrrd\" --ignore-metadata --rtol 0 --atol 0 && grep -q 'does not describe this axis' \"${WORK}/auto-cos.json\"")
set_tests_properties("resample: auto falls back to sinc where the in-plane spectrum does not describe the slices"
  PROPERTIES LABELS cli)
# A slice thickness in the NRRD header is what auto uses (the report says so), and it changes the result.
add_test(NAME "resample: auto takes the slice thickness from the NRRD header"
  COMMAND sh -c "\"${BIN}/fovea-volume-convert\" \"${FOVEA_TEST_DATA}/ct_chest_ctchest4.nrrd\" -o \"${WORK}/auto-thick.nhdr\" && sed -i 's/^kinds:/thicknesses: nan nan 10\\nkinds:/' \"${WORK}/auto-thick.nhdr\" && \"${BIN}/resample-iso\" \"${WORK}/auto-thick.nhdr\" -o \"${WORK}/auto-thick-out.nrrd\" --spacing 3.046876,3.046876,5 --report - --quiet && \"${BIN}/resample-iso\" \"${WORK}/auto-thick.nhdr\" -o \"${WORK}/auto-point-out.nrrd\" --spacing 3.046876,3.046876,5 --slice-thickness 0 --quiet && ! \"${BIN}/fovea-volume-compare\" \"${WORK}/auto-thick-out.nrrd\" \"${WORK}/auto-point-out.nrrd\" --ignore-metadata > /dev/null")
set_tests_properties("resample: auto takes the slice thickness from the NRRD header"
  PROPERTIES LABELS "cli;realdata" PASS_REGULAR_EXPRESSION "\"slice_thickness_source\": \"header \\(NRRD thicknesses")

# NIfTI against nibabel (issue 19): grids (sform, qform, neither, disagreeing, sheared), scaling, byte order,
# voxels, resampled outputs' affines, a .nii.gz input's pipeline stem, hostile files. nibabel from PyPI.
fovea_python_check("nifti: reads and writes what nibabel reads and writes (real volumes, oblique affines)" nifti_nibabel.py ${WORK}/nifti-nibabel "cli;realdata;format")
# Compressed outputs (issue 20): one standard stream that SimpleITK, pynrrd, nibabel, zlib and gunzip read
# bit-exact in every format, type and level; SimpleITK's compressed files read by fovea; corrupt files refused.
fovea_python_check("compress: every compressed output reads bit-exact in SimpleITK, pynrrd, nibabel, zlib and gunzip" compressed_readers.py ${WORK}/compressed-readers "cli;realdata;format")
# DICOM series folders made with pydicom from the real oblique MR, against dcm2niix (issue 19): sorting, rescale,
# RLE, --series, and the refusals (missing slice, tilt, mixed sizes, short pixels, not DICOM, empty).
fovea_python_check("dicom: series folders read as written and as dcm2niix reads them; broken series refused" dicom_series.py ${WORK}/dicom-series "cli;realdata;format")

# --- --labels (docs/methods.md 4.8): a label map in, only its labels out, in its integer type ---
file(WRITE ${WORK}/labels.nrrd "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 3\nspacings: 1 1 3\nencoding: ascii\n\n0 0 0 0 0 0 0 1 1 1 1 0 0 1 1 1 1 0 0 1 1 1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1 1 1 1 0 0 1 2 2 1 0 0 1 1 1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1 1 1 1 0 0 1 2 2 1 0 0 1 1 1 1 0 0 0 0 0 0 0\n")
add_test(NAME "resample: --labels keeps the labels and their integer type"
  COMMAND sh -c "\"${BIN}/resample-iso\" \"${WORK}/labels.nrrd\" -o - --spacing 1 --labels | \"${BIN}/fovea-volume-info\" -")
set_tests_properties("resample: --labels keeps the labels and their integer type" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "pixel type:  uint8\nsize: +6 5 9\n.*range: +0 \\.\\. 2\n")
add_test(NAME "rotate: --labels keeps the labels and their integer type"
  COMMAND sh -c "\"${BIN}/rotate-scaled\" \"${WORK}/labels.nrrd\" -o - --rotate 0,0,20 --spacing 1 --labels | \"${BIN}/fovea-volume-info\" -")
set_tests_properties("rotate: --labels keeps the labels and their integer type" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "pixel type:  uint8\n.*range: +0 \\.\\. 2\n")
fovea_expect_failure(labels-not-integers 1 "input.nrrd: --labels: label maps hold integers"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND resample-iso ${WORK}/input.nrrd -o ${OUT} --labels)
