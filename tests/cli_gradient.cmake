# SPDX-License-Identifier: GPL-3.0-or-later
# gradient-shade (issue 6): golden renderings and volumes, grids, vector files, responses, bad input.
# Included from tests/CMakeLists.txt after cli_tests.cmake (uses BIN, WORK, BAD, OUT, fovea_golden
# and fovea_expect_failure from there).

add_test(NAME "cli fixture: marschner-lobb 20"
  COMMAND ${BIN}/fovea-phantom marschner-lobb --size 20 -o ${WORK}/ml20.nrrd)
set_tests_properties("cli fixture: marschner-lobb 20" PROPERTIES FIXTURES_SETUP ml20 LABELS cli)

# Golden renderings (2-D volumes with the detector geometry). Every pixel is deterministic double
# arithmetic on float samples, so on this toolchain the results repeat to float rounding of the
# shade (< 1e-6); 1e-4 leaves room for libm differences in pow/cos. A silhouette pixel flipping
# between hit and miss would exceed it: that is a change worth seeing.
foreach(estimator central cubic-deriv bspline3-deriv)
  string(REPLACE "-" "_" tag ${estimator})
  fovea_golden(gradient_ml20_${tag}_render gradient-shade ${WORK}/ml20.nrrd --iso 0.5 --view 30,25 --detector 24
               --estimator ${estimator} RTOL 0 ATOL 1e-4)
  set_tests_properties("golden: gradient_ml20_${tag}_render" PROPERTIES FIXTURES_REQUIRED ml20)
endforeach()
fovea_golden(gradient_ml20_compare_render gradient-shade ${WORK}/ml20.nrrd --iso 0.5 --view 120,-20 --detector 20,16
             --compare central,cubic-deriv:-2,goss RTOL 0 ATOL 1e-4)
set_tests_properties("golden: gradient_ml20_compare_render" PROPERTIES FIXTURES_REQUIRED ml20)

add_test(NAME "gradient-shade: magnitude goldens, grids, vector files and the response table"
  COMMAND ${CMAKE_COMMAND} -DGS=${BIN}/gradient-shade -DFVR=${BIN}/fvr-project -DINFO=${BIN}/fovea-volume-info -DCOMPARE=${BIN}/fovea-volume-compare
          -DWORK=${WORK} -DGOLDEN=${CMAKE_CURRENT_SOURCE_DIR}/golden -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_gradient_shade.cmake)
set_tests_properties("gradient-shade: magnitude goldens, grids, vector files and the response table" PROPERTIES
  FIXTURES_REQUIRED ml20 LABELS "cli;golden")

# --gradient-out and --magnitude-out values against analytic gradients on an anisotropic oblique grid (numpy,
# pynrrd): spectral exact and central's closed form at the voxels, ramps on other grids, magnitude = norm.
fovea_python_check("gradient-shade: --gradient-out values per mm against analytic gradients (cosines, ramps, other grids)" gradient_values.py ${WORK}/gradient-values cli)

# Vector volumes (issue 22 item 2): volume-info and volume-convert read gradient-shade's --gradient-out; convert keeps
# them as vectors in another format or takes one component or the length; the other tools refuse them with how to.
add_test(NAME "cli fixture: a gradient vector volume"
  COMMAND ${BIN}/gradient-shade ${WORK}/ml20.nrrd --gradient-out ${WORK}/ml20-grad.nrrd --magnitude-out ${WORK}/ml20-mag.nrrd --quiet)
set_tests_properties("cli fixture: a gradient vector volume" PROPERTIES FIXTURES_REQUIRED ml20 FIXTURES_SETUP ml20grad LABELS cli)
add_test(NAME "volume-info and volume-convert read vector volumes; --component takes one or the length"
  COMMAND sh -c "set -e; W=\"${WORK}\"; B=\"${BIN}\"; \
\"$B/fovea-volume-info\" \"$W/ml20-grad.nrrd\" | grep -q '^pixel type: *float x 3 (a vector per voxel)$'; \
\"$B/fovea-volume-convert\" \"$W/ml20-grad.nrrd\" -o \"$W/ml20-grad.mha\"; \
\"$B/fovea-volume-info\" \"$W/ml20-grad.mha\" | grep -q '^pixel type: *float x 3'; \
for c in 0 1 2; do \"$B/fovea-volume-convert\" \"$W/ml20-grad.nrrd\" -o \"$W/c$c-nrrd.nrrd\" --component $c; \
  \"$B/fovea-volume-convert\" \"$W/ml20-grad.mha\" -o \"$W/c$c-mha.nrrd\" --component $c; \
  \"$B/fovea-volume-compare\" \"$W/c$c-nrrd.nrrd\" \"$W/c$c-mha.nrrd\" --rtol 0 --atol 0 --ignore-metadata > /dev/null; done; \
! \"$B/fovea-volume-compare\" \"$W/c0-nrrd.nrrd\" \"$W/c1-nrrd.nrrd\" --ignore-metadata > /dev/null; \
\"$B/fovea-volume-convert\" \"$W/ml20-grad.nrrd\" -o \"$W/length.nrrd\" --component magnitude; \
\"$B/fovea-volume-compare\" \"$W/length.nrrd\" \"$W/ml20-mag.nrrd\" --rtol 1e-6 --atol 1e-6 --ignore-metadata > /dev/null; echo checked")
set_tests_properties("volume-info and volume-convert read vector volumes; --component takes one or the length" PROPERTIES
  FIXTURES_REQUIRED ml20grad LABELS cli PASS_REGULAR_EXPRESSION "checked")
fovea_expect_failure(vector-volume-into-fvr-project 1
  "ml20-grad.nrrd: a volume of 3-component vectors \\(such as gradient-shade's --gradient-out\\), not scalars: fovea-volume-convert .*ml20-grad.nrrd -o OUT --component 0\\|1\\|2\\|magnitude takes one component or the vectors' length$"
  INPUT ${WORK}/ml20-grad.nrrd OUTPUT ${OUT} COMMAND fvr-project ${WORK}/ml20-grad.nrrd -o ${OUT})
set_tests_properties("bad input: vector-volume-into-fvr-project" PROPERTIES FIXTURES_REQUIRED "cli_input;ml20grad")
fovea_expect_failure(component-of-scalars 1 "input.nrrd: --component: the volume holds scalars, not vectors$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND fovea-volume-convert ${WORK}/input.nrrd -o ${OUT} --component 1)

# Bad input and usage.
fovea_expect_failure(gradient-no-output 2 "give at least one output: -o, --gradient-out, --magnitude-out or --response-out$"
  INPUT ${WORK}/input.nrrd COMMAND gradient-shade ${WORK}/input.nrrd)
fovea_expect_failure(gradient-render-without-iso 2 "--iso: the iso-value is required to render with -o$"
  INPUT ${WORK}/input.nrrd OUTPUT ${WORK}/out.png COMMAND gradient-shade ${WORK}/input.nrrd -o ${WORK}/out.png)
fovea_expect_failure(gradient-iso-without-render 2 "--iso: applies to the rendering, which needs -o$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${WORK}/input.nrrd --magnitude-out ${OUT} --iso 3)
fovea_expect_failure(gradient-bad-width 2 "--estimator: ideal-trunc: width must be 4, 6 or 10, not 5$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${WORK}/input.nrrd --magnitude-out ${OUT} --estimator ideal-trunc --width 5)
fovea_expect_failure(gradient-unknown-estimator 2 "--estimator: "
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${WORK}/input.nrrd --magnitude-out ${OUT} --estimator sobel)
fovea_expect_failure(gradient-unknown-compare 2 "--compare: unknown gradient estimator 'sobel'"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${WORK}/input.nrrd -o ${OUT} --iso 0.5 --compare central,sobel)
fovea_expect_failure(gradient-compare-bad-parameter 2 "--compare: 'central:2': central takes no parameter$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${WORK}/input.nrrd -o ${OUT} --iso 0.5 --compare central:2)
fovea_expect_failure(gradient-like-and-spacing 2 "--like and --spacing: give one of them$"
  INPUT ${WORK}/input.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${WORK}/input.nrrd --magnitude-out ${OUT} --like ${WORK}/input.nrrd --spacing 2)
fovea_expect_failure(gradient-vector-as-image 2 "g.png: unsupported volume format '.png'"
  INPUT ${WORK}/input.nrrd OUTPUT ${WORK}/g.png COMMAND gradient-shade ${WORK}/input.nrrd --gradient-out ${WORK}/g.png)
fovea_expect_failure(gradient-output-equals-input 1 "input.nrrd: output is the same file as input"
  INPUT ${WORK}/input.nrrd OUTPUT ${WORK}/input.nrrd COMMAND gradient-shade ${WORK}/input.nrrd --magnitude-out ${WORK}/input.nrrd)
fovea_expect_failure(gradient-nan-input 1 "${NAN_REFUSED}"
  INPUT ${BAD}/nan.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${BAD}/nan.nrrd --magnitude-out ${OUT})
fovea_expect_failure(gradient-missing-input 1 "nothing.nrrd: no such file$"
  OUTPUT ${OUT} COMMAND gradient-shade ${BAD}/nothing.nrrd --magnitude-out ${OUT})
file(WRITE ${BAD}/flat.nrrd "NRRD0004\ntype: float\ndimension: 3\nsizes: 3 3 1\nencoding: ascii\n\n1 2 3 4 5 6 7 8 9\n")
fovea_expect_failure(gradient-render-flat-volume 1 "flat.nrrd: rendering needs at least 2 samples along every axis$"
  INPUT ${BAD}/flat.nrrd OUTPUT ${OUT} COMMAND gradient-shade ${BAD}/flat.nrrd -o ${OUT} --iso 3)
# Several outputs: a rendering that fails leaves the other outputs unwritten too.
fovea_expect_failure(gradient-failed-render-writes-nothing 1 "flat.nrrd: rendering needs at least 2 samples along every axis$"
  INPUT ${BAD}/flat.nrrd OUTPUT ${WORK}/flat-magnitude.nrrd
  COMMAND gradient-shade ${BAD}/flat.nrrd -o ${WORK}/flat.png --iso 3 --magnitude-out ${WORK}/flat-magnitude.nrrd)
