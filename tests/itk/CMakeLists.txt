# SPDX-License-Identifier: GPL-3.0-or-later
# rotate-scaled against ITK's ResampleImageFilter (issue 7). Its own folder
# because include(ITK_USE_FILE) applies to a whole directory (BUILD-NOTES).
find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKCommon ITKTransform ITKImageFunction ITKImageGrid ITKIOTransformBase ITKIOTransformInsightLegacy)
include(${ITK_USE_FILE})

add_executable(fovea_rotate_itk_tests ${CMAKE_CURRENT_SOURCE_DIR}/../test_rotate_itk.cpp)
target_include_directories(fovea_rotate_itk_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_compile_definitions(fovea_rotate_itk_tests PRIVATE FOVEA_TEST_DATA="${FOVEA_TEST_DATA}")
target_link_libraries(fovea_rotate_itk_tests PRIVATE fovea_rotate_step ${ITK_LIBRARIES} Catch2::Catch2WithMain)
catch_discover_tests(fovea_rotate_itk_tests TEST_PREFIX "io: rotate-itk: " EXTRA_ARGS --warn NoTests PROPERTIES LABELS io)
