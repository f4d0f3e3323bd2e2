# SPDX-License-Identifier: GPL-3.0-or-later
# libFuzzer targets (clang only: configure a separate build with
#   CC=clang CXX=clang++ cmake -B build/fuzz -G Ninja -DFOVEA_FUZZ=ON
# ). `ctest -L fuzz` runs each for 30 s from its committed seed corpus;
# longer campaigns: build/fuzz/tests/fuzz/fuzz_NAME -max_total_time=600 CORPUS_COPY.
function(fovea_fuzz_target name corpus_name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus-${name})
  add_test(NAME "fuzz: ${name} (30 s)"
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0
            ${CMAKE_CURRENT_BINARY_DIR}/${name} -max_total_time=30 -timeout=10 -rss_limit_mb=2048 ${corpus}
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus_name})
  set_tests_properties("fuzz: ${name} (30 s)" PROPERTIES LABELS fuzz TIMEOUT 120 FIXTURES_REQUIRED fuzz-corpus-${name})
  add_test(NAME "fuzz: ${name} corpus folder" COMMAND ${CMAKE_COMMAND} -E make_directory ${corpus})
  set_tests_properties("fuzz: ${name} corpus folder" PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz-corpus-${name})
endfunction()

fovea_fuzz_target(fuzz_volume_header volume_header fovea_volume_io)
fovea_fuzz_target(fuzz_wavelet_stream wavelet_stream fovea_projection_tools)
fovea_fuzz_target(fuzz_pipeline_spec pipeline_spec fovea_pipeline)
fovea_fuzz_target(fuzz_transform_file transform_file fovea_volume_io)
fovea_fuzz_target(fuzz_nifti_header nifti_header fovea_volume_io)
