# SPDX-License-Identifier: GPL-3.0-or-later
# gradient-shade outputs other than the rendering (-DGS=tool -DINFO=volume-info -DCOMPARE=fovea-volume-compare
# -DWORK=folder -DGOLDEN=tests/golden). With FOVEA_REGENERATE_GOLDENS=1 the magnitude goldens are
# replaced on purpose, as run_golden.cmake does.
set(ML ${WORK}/ml20.nrrd)
function(run)
  execute_process(COMMAND ${GS} ${ML} ${ARGN} --quiet RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "gradient-shade ${ARGN} exited with ${rc}: ${err}")
  endif()
endfunction()
function(golden name file rtol atol)
  if("$ENV{FOVEA_REGENERATE_GOLDENS}" STREQUAL "1")
    file(COPY_FILE ${file} ${GOLDEN}/${name}.nrrd)
    message(STATUS "regenerated ${GOLDEN}/${name}.nrrd")
    return()
  endif()
  execute_process(COMMAND ${COMPARE} ${file} ${GOLDEN}/${name}.nrrd --rtol ${rtol} --atol ${atol} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${file} differs from ${GOLDEN}/${name}.nrrd")
  endif()
endfunction()
function(expect_info file regex)
  execute_process(COMMAND ${INFO} ${file} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR NOT out MATCHES "${regex}")
    message(FATAL_ERROR "volume-info ${file}: expected '${regex}' in:\n${out}")
  endif()
endfunction()

# Magnitudes on the input grid. cubic-deriv is double arithmetic on float samples (float output
# rounding only: rtol 1e-6); spectral goes through float FFTs whose rounding depends on the plan,
# ~ eps log2(N) |f| = 6e-8 x 13 x 1 < 1e-6 of the largest gradient: atol 1e-5.
file(REMOVE ${WORK}/gs-mag-cubic.nrrd ${WORK}/gs-mag-spectral.nrrd)
run(--magnitude-out ${WORK}/gs-mag-cubic.nrrd --estimator cubic-deriv)
golden(gradient_ml20_magnitude_cubic ${WORK}/gs-mag-cubic.nrrd 1e-6 1e-7)
run(--magnitude-out ${WORK}/gs-mag-spectral.nrrd --estimator spectral --plan estimate)
golden(gradient_ml20_magnitude_spectral ${WORK}/gs-mag-spectral.nrrd 0 1e-5)

# Other grids: --spacing 2 halves the size about the same centre; --like takes a reference's grid.
run(--magnitude-out ${WORK}/gs-mag-s2.nrrd --spacing 2)
expect_info(${WORK}/gs-mag-s2.nrrd "size: +10 10 10\n")
expect_info(${WORK}/gs-mag-s2.nrrd "spacing: +2 2 2\n")
run(--magnitude-out ${WORK}/gs-mag-like.nrrd --like ${WORK}/gs-mag-s2.nrrd --estimator bspline3-deriv)
expect_info(${WORK}/gs-mag-like.nrrd "size: +10 10 10\n")
# --like a grid and --spacing making that grid sample the same positions: the same magnitudes, bit for bit.
run(--magnitude-out ${WORK}/gs-mag-s2-bspline.nrrd --spacing 2 --estimator bspline3-deriv)
execute_process(COMMAND ${COMPARE} ${WORK}/gs-mag-like.nrrd ${WORK}/gs-mag-s2-bspline.nrrd --rtol 0 --atol 0 --ignore-metadata
                RESULT_VARIABLE rc OUTPUT_VARIABLE said)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "--like and --spacing on the same grid differ: ${said}")
endif()

# The gradient file is a 3-component vector volume, as volume-info reads it.
run(--gradient-out ${WORK}/gs-grad.nrrd)
execute_process(COMMAND ${INFO} ${WORK}/gs-grad.nrrd OUTPUT_VARIABLE said ERROR_VARIABLE err RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT said MATCHES "pixel type: +float x 3 \\(a vector per voxel\\)")
  message(FATAL_ERROR "gs-grad.nrrd is not a 3-component vector volume: ${said}${err}")
endif()

# The response table: a header naming every estimator and 257 rows from omega = 0 to 2 pi.
run(--response-out ${WORK}/gs-response.csv)
file(STRINGS ${WORK}/gs-response.csv lines)
list(LENGTH lines count)
list(GET lines 0 header)
if(NOT count EQUAL 258 OR NOT header MATCHES "^omega,ideal,central continuous,central t=0,.*spectral t=0.5$")
  message(FATAL_ERROR "gs-response.csv: ${count} lines, header '${header}'")
endif()
list(GET lines 1 first)
if(NOT first MATCHES "^0.000000,0.000000,0.000000,")
  message(FATAL_ERROR "gs-response.csv: the first row must be omega = 0 with zero responses: '${first}'")
endif()
# Responses with closed forms, at omega = pi/2 (row 64 of 256 steps over [0, 2 pi]): the ideal derivative's is
# omega, central differences' on the grid sin(omega) = 1, the half-voxel difference's halfway between samples
# 2 sin(omega / 2) = sqrt(2); printed to 6 decimals, none near a rounding boundary.
string(REPLACE "," ";" names "${header}")
list(GET lines 65 row)
string(REPLACE "," ";" values "${row}")
foreach(check "omega=1.570796" "ideal=1.570796" "central t=0=1.000000" "intermediate t=0.5=1.414214")
  string(FIND "${check}" "=" cut REVERSE)
  string(SUBSTRING "${check}" 0 ${cut} column)
  math(EXPR from "${cut} + 1")
  string(SUBSTRING "${check}" ${from} -1 expected)
  list(FIND names "${column}" at)
  if(at LESS 0)
    message(FATAL_ERROR "gs-response.csv: no column '${column}'")
  endif()
  list(GET values ${at} got)
  if(NOT got STREQUAL expected)
    message(FATAL_ERROR "gs-response.csv at omega = pi/2: ${column} is ${got}, expected ${expected}")
  endif()
endforeach()

# Renderings use fvr-project's detector for the same --view: identical image geometry.
run(-o ${WORK}/gs-view.nrrd --iso 0.5 --view 30,25 --detector 24,20)
execute_process(COMMAND ${FVR} ${ML} -o ${WORK}/gs-fvr-view.nrrd --view 30,25 --detector 24,20 --plan estimate --quiet
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fvr-project exited with ${rc}")
endif()
# fovea-volume-compare checks the geometry (to 1e-9 relative) before the samples; a projection and a
# rendering differ in value, so the sample check is switched off with an unreachable RMS limit.
execute_process(COMMAND ${COMPARE} ${WORK}/gs-view.nrrd ${WORK}/gs-fvr-view.nrrd --ignore-metadata --rms-rtol 1e30
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the rendering's geometry differs from fvr-project's detector for the same view")
endif()
