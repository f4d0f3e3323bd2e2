# SPDX-License-Identifier: GPL-3.0-or-later
find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKCommon ITKIOImageBase ITKIONRRD ITKIOMeta ITKIONIFTI ITKIOGDCM ITKIOTransformBase ITKIOTransformInsightLegacy)
find_package(ZLIB REQUIRED)
# ISA-L (libisal-dev): deflate and inflate of compressed volumes, about 25x zlib's default level and 2x its
# inflate (docs/methods.md 2, compression). Debian ships no CMake or pkg-config file for it.
find_library(ISAL_LIBRARY NAMES isal REQUIRED)
find_path(ISAL_INCLUDE_DIR isa-l/igzip_lib.h REQUIRED)
# Registers the IO factories; applies to this directory only.
include(${ITK_USE_FILE})

add_library(fovea_volume_io STATIC volume_io.cpp volume_outputs.cpp step_tool.cpp transform_io.cpp metaimage_header.cpp
            nifti_header.cpp dicom_series.cpp deflate_codec.cpp volume_writer.cpp payload_reader.cpp)
target_sources(fovea_volume_io PRIVATE vector_volume_io.cpp)
# SYSTEM: ITK's headers would flood -Wall -Wextra.
target_include_directories(fovea_volume_io SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(fovea_volume_io PUBLIC fovea_cli PRIVATE ${ITK_LIBRARIES} ZLIB::ZLIB ${ISAL_LIBRARY})
target_include_directories(fovea_volume_io PRIVATE ${ISAL_INCLUDE_DIR})

# Debian's ITK headers know only gcc (itk_compiler_detection.h stops on clang):
# the clang fuzz build gives them gcc's detection results (tests/fuzz/itk_clang_shim.h).
if(FOVEA_FUZZ)
  target_compile_options(fovea_volume_io PRIVATE -include ${PROJECT_SOURCE_DIR}/tests/fuzz/itk_clang_shim.h)
endif()
