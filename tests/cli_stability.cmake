# SPDX-License-Identifier: GPL-3.0-or-later
# The warnings of measured failure zones (docs/stability.md, tools/common/stability_zones.hpp):
# given inside a zone, one line on stderr; not given with the defaults.
add_test(NAME "stability: fvr-project --interp linear --pad 0.3 warns"
  COMMAND ${BIN}/fvr-project ${WORK}/head32.nrrd -o ${WORK}/zone-linear.nrrd --interp linear --pad 0.3 --plan estimate)
set_tests_properties("stability: fvr-project --interp linear --pad 0.3 warns" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli
  PASS_REGULAR_EXPRESSION "fvr-project: warning: --interp linear with --pad 0.3 \\(under 0.45\\): aliasing")
add_test(NAME "stability: fvr-project --interp linear at the default pad does not warn"
  COMMAND ${BIN}/fvr-project ${WORK}/head32.nrrd -o ${WORK}/zone-linear-default.nrrd --interp linear --plan estimate)
set_tests_properties("stability: fvr-project --interp linear at the default pad does not warn" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli FAIL_REGULAR_EXPRESSION "warning")
add_test(NAME "stability: fvr-project with its defaults does not warn"
  COMMAND ${BIN}/fvr-project ${WORK}/head32.nrrd -o ${WORK}/zone-default.nrrd --plan estimate)
set_tests_properties("stability: fvr-project with its defaults does not warn" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli FAIL_REGULAR_EXPRESSION "warning")
add_test(NAME "stability: wavelet-preview --interp cubic --pad 0.05 warns (shared projection options)"
  COMMAND ${BIN}/wavelet-preview ${WORK}/head32.nrrd -o ${WORK}/zone-wavelet.nrrd --interp cubic --pad 0.05 --plan estimate)
set_tests_properties("stability: wavelet-preview --interp cubic --pad 0.05 warns (shared projection options)" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli
  PASS_REGULAR_EXPRESSION "wavelet-preview: warning: --interp cubic with --pad 0.05 \\(under 0.1\\)")
add_test(NAME "stability: resample-iso minifying with a spatial kernel warns"
  COMMAND ${BIN}/resample-iso ${WORK}/head32.nrrd -o ${WORK}/zone-minify.nrrd --method cubic --factor 0.5)
set_tests_properties("stability: resample-iso minifying with a spatial kernel warns" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli
  PASS_REGULAR_EXPRESSION "resample-iso: warning: axis 0: --method cubic minifies \\(factor 0.5\\) without low-pass")
add_test(NAME "stability: resample-iso freq on a 2-sample axis warns"
  COMMAND sh -c "\"${BIN}/fovea-phantom\" head --size 8,8,2 -o - | \"${BIN}/resample-iso\" - -o ${WORK}/zone-short.nrrd --factor 1,1,3")
set_tests_properties("stability: resample-iso freq on a 2-sample axis warns" PROPERTIES LABELS cli
  PASS_REGULAR_EXPRESSION "resample-iso: warning: axis 2 has only 2 samples: freq over/undershoots")
add_test(NAME "stability: resample-iso with its defaults does not warn"
  COMMAND ${BIN}/resample-iso ${WORK}/head32.nrrd -o ${WORK}/zone-default-resample.nrrd --factor 1,1,2.5)
set_tests_properties("stability: resample-iso with its defaults does not warn" PROPERTIES
  FIXTURES_REQUIRED head32 LABELS cli FAIL_REGULAR_EXPRESSION "warning")
