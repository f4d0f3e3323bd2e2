# SPDX-License-Identifier: GPL-3.0-or-later
# rotate-scaled command-line tests (issue 7): exact cases, the report, the
# transform file path, and bad input. Uses BIN, WORK, BAD, OUT and
# fovea_expect_failure from cli_tests.cmake (included before this file).
set(ROT ${BIN}/rotate-scaled)
set(RWORK ${WORK}/rotate)
file(MAKE_DIRECTORY ${RWORK})
set(TFM_HEAD "#Insight Transform File V1.0\n#Transform 0\n")
file(WRITE ${RWORK}/euler.tfm "${TFM_HEAD}Transform: Euler3DTransform_double_3_3\nParameters: 0.1 -0.2 0.3 1 -2 0.5\nFixedParameters: 0 0 0 0\n")
file(WRITE ${BAD}/garbage.tfm "this is not a transform\n")
file(WRITE ${BAD}/singular.tfm "${TFM_HEAD}Transform: AffineTransform_double_3_3\nParameters: 1 2 3 2 4 6 0 0 1 0 0 0\nFixedParameters: 0 0 0\n")
file(WRITE ${BAD}/two-d.tfm "${TFM_HEAD}Transform: Euler2DTransform_double_2_2\nParameters: 0.3 1 2\nFixedParameters: 0 0\n")
file(WRITE ${BAD}/two-transforms.tfm "${TFM_HEAD}Transform: TranslationTransform_double_3_3\nParameters: 1 2 3\nFixedParameters:\n#Transform 1\nTransform: TranslationTransform_double_3_3\nParameters: 1 2 3\nFixedParameters:\n")

# Exact cases: identity and 90-degree rotations are index copies in the freq path.
add_test(NAME "rotate: identity reproduces the input exactly"
  COMMAND sh -c "\"${ROT}\" \"${WORK}/input.nrrd\" -o \"${RWORK}/identity.nrrd\" --rotate 0,0,0 && \"${BIN}/fovea-volume-compare\" \"${RWORK}/identity.nrrd\" \"${WORK}/input.nrrd\" --rtol 0 --atol 0 --ignore-metadata")
# About the oblique series' slice normal (its third axis direction, as volume-info prints it to 9 digits):
# in index space a 90-degree turn of the square in-plane voxels, i.e. a permutation up to the 1e-9 of the
# printed axis; the residual shears of ~1e-9 samples cost float FFT rounding only (~1e-6 RMS relative).
add_test(NAME "rotate: +90 then -90 degrees about an oblique volume's slice normal is lossless"
  COMMAND sh -c "\"${ROT}\" \"${PD}\" -o \"${RWORK}/pd90.nrrd\" --axis 0,-0.134157994,0.990959955 --angle 90 && \"${ROT}\" \"${RWORK}/pd90.nrrd\" -o \"${RWORK}/pd90back.nrrd\" --axis 0,-0.134157994,0.990959955 --angle -90 --reference \"${PD}\" && \"${BIN}/fovea-volume-compare\" \"${RWORK}/pd90back.nrrd\" \"${PD}\" --rms-rtol 1e-5 --ignore-metadata")
add_test(NAME "rotate: 90-degree turns of an axis-aligned volume are exact index copies"
  COMMAND sh -c "\"${ROT}\" \"${WORK}/input.nrrd\" -o \"${RWORK}/q90.nrrd\" --rotate 90,0,-90 && \"${ROT}\" \"${RWORK}/q90.nrrd\" -o \"${RWORK}/q90back.nrrd\" --rotate 90,0,-90 --invert && \"${BIN}/fovea-volume-compare\" \"${RWORK}/q90back.nrrd\" \"${WORK}/input.nrrd\" --rtol 0 --atol 0 --ignore-metadata")
# --invert must apply the inverse: the same samples as the inverse written out as an AffineTransform (R^T and
# -R^T t of ITK's Euler3D R = Rz Rx Ry, computed with numpy to 17 digits). The two matrices agree to a double
# ulp, so the cubic samples agree to float rounding (RTOL 1e-6, ATOL 1e-6 max|b| with max|b| <= 1); with
# --invert ignored they differ by the whole rotation.
file(WRITE ${RWORK}/euler-inverse.tfm "${TFM_HEAD}Transform: AffineTransform_double_3_3\nParameters: 0.94215466351136834 0.27068148839190342 0.19767681165408388 -0.29404383655185584 0.95056378592206336 0.099833416646828155 -0.16088136066569614 -0.15218416716418803 0.97517032720181596 -0.49963009255460344 2.1452547000725684 -0.63107213726358791\nFixedParameters: 0 0 0\n")
add_test(NAME "rotate: --transform with --invert equals the inverse transform written out"
  COMMAND sh -c "set -e; \"${ROT}\" \"${WORK}/input.nrrd\" -o \"${RWORK}/euler-inverted.nrrd\" --transform \"${RWORK}/euler.tfm\" --invert --method cubic --reference \"${WORK}/input.nrrd\"; \
\"${ROT}\" \"${WORK}/input.nrrd\" -o \"${RWORK}/euler-inverse.nrrd\" --transform \"${RWORK}/euler-inverse.tfm\" --method cubic --reference \"${WORK}/input.nrrd\"; \
\"${BIN}/fovea-volume-compare\" \"${RWORK}/euler-inverted.nrrd\" \"${RWORK}/euler-inverse.nrrd\" --rtol 1e-6 --atol 1e-6 --ignore-metadata")
# Accuracy of a rotation that is not an index copy: Gaussians on an anisotropic oblique grid, rotated 37 degrees
# about an oblique axis, scaled and translated (and the same as an ITK transform file), against the analytically
# moved function at the output's voxel positions; freq within its derived bound (tests/cli/rotate_values.py),
# the spatial kernels less accurate.
fovea_python_check("rotate: an oblique rotation with scaling matches the analytically moved object (freq within its bound)" rotate_values.py ${RWORK}/values cli)
# --fill defaults to the input's background (issue 22 item 4): the median of its border, CT air for the head CT
# (not a frame of 0 HU), in the report; a constant volume rotated stays constant; --fill VALUE still rules.
add_test(NAME "rotate: the default fill is the input's border median, in the report"
  COMMAND ${ROT} ${FOVEA_TEST_DATA}/ct_head_promed0051.nrrd -o ${RWORK}/head-rotated.nrrd --rotate 0,0,10 --method linear --report - --quiet)
set_tests_properties("rotate: the default fill is the input's border median, in the report" PROPERTIES LABELS "cli;realdata"
  PASS_REGULAR_EXPRESSION "\"fill\": {\n *\"from\": \"the input's border \\(median\\)\",\n *\"value\": -998.0")
file(WRITE ${RWORK}/constant.nrrd "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4 4\nencoding: ascii\n\n100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100 100\n")
add_test(NAME "rotate: a constant volume rotated by default is constant; --fill 0 frames it"
  COMMAND sh -c "set -e; \"${ROT}\" \"${RWORK}/constant.nrrd\" -o \"${RWORK}/constant-rotated.nrrd\" --rotate 0,0,45 --method linear; \
\"${BIN}/fovea-volume-info\" \"${RWORK}/constant-rotated.nrrd\" | grep -q '^range: *100 .. 100$'; \
\"${ROT}\" \"${RWORK}/constant.nrrd\" -o \"${RWORK}/constant-framed.nrrd\" --rotate 0,0,45 --method linear --fill 0; \
\"${BIN}/fovea-volume-info\" \"${RWORK}/constant-framed.nrrd\" | grep -q '^range: *0 .. 100$'; echo checked")
set_tests_properties("rotate: a constant volume rotated by default is constant; --fill 0 frames it" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "checked")
# The report names the file's transform type (and the run succeeds: the exit status is not hidden by a regex).
add_test(NAME "rotate: the report names the transform file's type"
  COMMAND sh -c "set -e; report=$(\"${ROT}\" \"${WORK}/input.nrrd\" -o \"${RWORK}/euler.nrrd\" --transform \"${RWORK}/euler.tfm\" --report -); \
echo \"$report\" | grep -q '\"type\": \"Euler3DTransform\"'")
set_tests_properties("rotate: identity reproduces the input exactly" "rotate: 90-degree turns of an axis-aligned volume are exact index copies"
  "rotate: --transform with --invert equals the inverse transform written out" "rotate: the report names the transform file's type"
  PROPERTIES LABELS cli FIXTURES_REQUIRED cli_input)
set_tests_properties("rotate: +90 then -90 degrees about an oblique volume's slice normal is lossless" PROPERTIES LABELS "cli;realdata")
add_test(NAME "rotate: the report names the factorization, its 90-degree split and peak memory"
  COMMAND ${ROT} ${WORK}/input.nrrd -o ${RWORK}/report.nrrd --rotate 10,20,120 --scale 1.2 --report -)
set_tests_properties("rotate: the report names the factorization, its 90-degree split and peak memory" PROPERTIES
  LABELS cli FIXTURES_REQUIRED cli_input
  PASS_REGULAR_EXPRESSION "\"peak_rss_mib\".*\"max_shear\".*\"ninety_degree_split\": \"[xyz]<-.*\"order\": \"[xyz](,[xyz])*\"")
add_test(NAME "rotate: --help lists the rotation, transform and grid options" COMMAND ${ROT} --help)
set_tests_properties("rotate: --help lists the rotation, transform and grid options" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "--rotate AX,AY,AZ.*--axis X,Y,Z.*--angle DEG.*--transform FILE.*--invert.*--reference REF.*--fill VALUE.*--method")

# Bad input: exit 1 naming the file, usage: exit 2; nothing written.
fovea_expect_failure(rotate-garbage-transform 1 "garbage.tfm: not a readable ITK transform file"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${BAD}/garbage.tfm)
fovea_expect_failure(rotate-missing-transform 1 "nothing.tfm: no such file$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${BAD}/nothing.tfm)
fovea_expect_failure(rotate-singular-transform 1 "singular.tfm: the transform's matrix is singular"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${BAD}/singular.tfm)
fovea_expect_failure(rotate-2d-transform 1 "two-d.tfm: not a readable ITK transform file: Euler2DTransform is not a 3-D transform \\(2_2\\)$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${BAD}/two-d.tfm)
fovea_expect_failure(rotate-two-transforms 1 "two-transforms.tfm: holds 2 transforms; expected one"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${BAD}/two-transforms.tfm)
fovea_expect_failure(rotate-zero-scale 2 "--scale: factors must be non-zero"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --scale 1,0,1)
fovea_expect_failure(rotate-two-rotations 2 "--rotate and --axis/--angle: give one rotation"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --rotate 1,2,3 --axis 0,0,1 --angle 5)
fovea_expect_failure(rotate-axis-without-angle 2 "--axis and --angle: give both"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --axis 0,0,1)
fovea_expect_failure(rotate-zero-axis 2 "--axis: the axis has zero length"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --axis 0,0,0 --angle 5)
fovea_expect_failure(rotate-transform-and-motion 2 "--transform: give either a transform file or"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --transform ${RWORK}/euler.tfm --rotate 1,2,3)
fovea_expect_failure(rotate-bad-method 2 "--method: expected one of auto, freq, cubic"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --method lanczos)
fovea_expect_failure(rotate-huge-grid 2 "output grid of .* samples is too large"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --scale 1000)
fovea_expect_failure(rotate-nan-input 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${BAD}/nan.nrrd -o ${OUT} --rotate 0,0,10)
fovea_expect_failure(rotate-missing-reference 1 "nothing.nrrd: no such file$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --rotate 0,0,10 --reference ${BAD}/nothing.nrrd)
fovea_expect_failure(rotate-spacing-and-reference 2 "--spacing and --reference: the reference sets the grid"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd -o ${OUT} --spacing 2 --reference ${WORK}/input.nrrd)

# Grid options: --spacing sets the bounding-box grid's spacing; --reference takes the reference's grid exactly.
add_test(NAME "rotate: --spacing gives the bounding box at that spacing"
  COMMAND sh -c "\"${ROT}\" \"${WORK}/input.nrrd\" -o - --rotate 0,0,45 --spacing 0.5 | \"${BIN}/fovea-volume-info\" -")
set_tests_properties("rotate: --spacing gives the bounding box at that spacing" PROPERTIES LABELS cli FIXTURES_REQUIRED cli_input
  PASS_REGULAR_EXPRESSION "size: +16 16 11\nspacing: +0.5 0.5 0.5\n")
add_test(NAME "rotate: --reference resamples onto the reference's oblique grid"
  COMMAND sh -c "\"${ROT}\" \"${WORK}/input.nrrd\" -o - --rotate 5,0,0 --reference \"${PD}\" --method linear --fill -1 | \"${BIN}/fovea-volume-info\" -")
set_tests_properties("rotate: --reference resamples onto the reference's oblique grid" PROPERTIES LABELS "cli;realdata" FIXTURES_REQUIRED cli_input
  PASS_REGULAR_EXPRESSION "size: +256 256 20\nspacing: +0.859375 0.859375 7.00052432\n.*range: +-1 \\.\\. ")

# A transform type without its _double_3_3 suffix: refused before ITK's reader (which throws
# std::out_of_range on it; found by fuzzing).
file(WRITE ${BAD}/odd-type.tfm "#Insight Transform File V1.0\n#Transform 0\nTransform: Euler3DTransform_dters\nParameters: 0 0 0 0 0 0\nFixedParameters: 0 0 0 0\n")
fovea_expect_failure(rotate-transform-odd-type 1 "odd-type.tfm: not a readable ITK transform file: transform type 'Euler3DTransform_dters' is not NAME_double_N_M$"
  INPUT ${BAD}/odd-type.tfm OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd --transform ${BAD}/odd-type.tfm -o ${OUT})
# "Transform :" (a space before the colon) is a Transform line to ITK's reader, which made the unsupported
# float VersorTransform and leaked it on the refused path (./dev fuzz's finding): refused before ITK sees it.
file(WRITE ${BAD}/spaced-key.tfm "#Insight Transform File V1.0\n#Transform 0\nTransform :VersorTransform_float_3_3\nParameters: 0 0 0.1\n")
fovea_expect_failure(rotate-transform-spaced-key 1 "spaced-key.tfm: not a readable ITK transform file: transform type VersorTransform is not one fovea reads \\(linear 3-D transforms only\\)$"
  INPUT ${BAD}/spaced-key.tfm OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd --transform ${BAD}/spaced-key.tfm -o ${OUT})
fovea_expect_failure(rotate-transform-parameters-first 1 "params-first.tfm: not a readable ITK transform file: parameters \\(line 3\\) before any \"Transform:\" line$"
  INPUT ${BAD}/params-first.tfm OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd --transform ${BAD}/params-first.tfm -o ${OUT})
file(WRITE ${BAD}/params-first.tfm "#Insight Transform File V1.0\n#Transform 0\nParameters: 0 0 0.1 1 2 3\nTransform: VersorRigid3DTransform_double_3_3\nFixedParameters: 1 1 1\n")
fovea_expect_failure(rotate-transform-parameter-count 1 "count.tfm: not a readable ITK transform file: VersorRigid3DTransform with 5 parameters \\(line 4\\)$"
  INPUT ${BAD}/count.tfm OUTPUT ${OUT} COMMAND rotate-scaled ${WORK}/input.nrrd --transform ${BAD}/count.tfm -o ${OUT})
file(WRITE ${BAD}/count.tfm "#Insight Transform File V1.0\n#Transform 0\nTransform: VersorRigid3DTransform_double_3_3\nParameters: 0 0 0.1 1 2\nFixedParameters: 1 1 1\n")
