# SPDX-License-Identifier: GPL-3.0-or-later
find_package(Catch2 2 REQUIRED)
include(Catch)

# Real volumes the repository carries (tests/data/PROVENANCE.md).
set(FOVEA_TEST_DATA "${PROJECT_SOURCE_DIR}/tests/data")
add_test(NAME "data: tests/data holds the files its SHA256SUMS lists, unchanged" COMMAND sha256sum --check --quiet SHA256SUMS
         WORKING_DIRECTORY ${FOVEA_TEST_DATA})
set_tests_properties("data: tests/data holds the files its SHA256SUMS lists, unchanged" PROPERTIES LABELS cli)

# Library and tool-layer unit tests: no ITK, no OpenImageIO, so they link and start fast.
add_executable(fovea_unit_tests
  test_volume.cpp
  test_fft.cpp
  test_phantoms.cpp
  test_params.cpp
  test_files.cpp
  test_resample.cpp
  test_spectrum_matched.cpp
  test_label_resample.cpp
  test_kernels.cpp
  test_projection.cpp
  test_wavelets.cpp
  test_stability_zones.cpp
)
target_link_libraries(fovea_unit_tests PRIVATE fovea_fvr fovea_cli fovea_spectrum_choice Catch2::Catch2WithMain)
target_compile_definitions(fovea_unit_tests PRIVATE FOVEA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
catch_discover_tests(fovea_unit_tests TEST_PREFIX "unit: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS unit)

# Gradient estimators (issue 6): library only, fast to link.
add_executable(fovea_gradient_tests test_gradient_estimators.cpp)
target_link_libraries(fovea_gradient_tests PRIVATE fovea_fvr Catch2::Catch2WithMain)
catch_discover_tests(fovea_gradient_tests TEST_PREFIX "gradient: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS unit)

add_executable(fovea_gradient_tool_tests test_gradient_shade.cpp)
target_link_libraries(fovea_gradient_tool_tests PRIVATE fovea_gradient_steps Catch2::Catch2WithMain)
catch_discover_tests(fovea_gradient_tool_tests TEST_PREFIX "gradient-shade: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS io)

# Tool-layer formats that need no ITK or OpenImageIO.
add_executable(fovea_format_tests test_wavelet_stream.cpp test_spectrum_cache.cpp test_projection_defaults.cpp)
target_link_libraries(fovea_format_tests PRIVATE fovea_projection_tools Catch2::Catch2WithMain)
catch_discover_tests(fovea_format_tests TEST_PREFIX "format: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS format)

add_executable(fovea_io_tests test_volume_io.cpp test_deflate_codec.cpp)
target_compile_definitions(fovea_io_tests PRIVATE FOVEA_TEST_DATA="${FOVEA_TEST_DATA}")
find_package(ZLIB REQUIRED)
target_link_libraries(fovea_io_tests PRIVATE fovea_volume_io ZLIB::ZLIB Catch2::Catch2WithMain)
catch_discover_tests(fovea_io_tests TEST_PREFIX "io: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS io)

pkg_check_modules(OIIO_TESTS REQUIRED IMPORTED_TARGET OpenImageIO)
add_executable(fovea_image_tests test_image_io.cpp)
target_link_libraries(fovea_image_tests PRIVATE fovea_image_io PkgConfig::OIIO_TESTS Catch2::Catch2WithMain)
catch_discover_tests(fovea_image_tests TEST_PREFIX "image: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS image)

include(cli_tests.cmake)
include(cli_pipeline.cmake)
if(FOVEA_FUZZ)
  add_subdirectory(fuzz)
endif()
include(cli_gradient.cmake)

# rotate-scaled's library (issue 7): factorization, frequency-domain shears, spatial affine resampling.
add_executable(fovea_rotate_tests test_beam_shear.cpp)
target_link_libraries(fovea_rotate_tests PRIVATE fovea_resample Catch2::Catch2WithMain)
catch_discover_tests(fovea_rotate_tests TEST_PREFIX "rotate: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS unit)
add_subdirectory(itk)
include(cli_rotate.cmake)
include(cli_stability.cmake)
include(cli_compare.cmake)
include(cli_install.cmake)
include(cli_docs.cmake)
