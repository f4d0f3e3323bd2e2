# SPDX-License-Identifier: GPL-3.0-or-later
# Debian's OpenImageIO CMake config is broken; its pkg-config file works.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# OpenImageIO only in a plugin the tools load when they write an image (image_writer_plugin.hpp): about 240
# shared libraries and 0.15 s that every other run of an image-capable tool (--version, NRRD outputs) skips.
add_library(fovea_image_io STATIC image_io.cpp)
target_link_libraries(fovea_image_io PUBLIC fovea_volume_io PRIVATE ${CMAKE_DL_LIBS})
if(FOVEA_SANITIZE)
  # LeakSanitizer's tracer crashes at exit (signal 11) once a dlopen'ed OpenImageIO has run, every time
  # wavelet-preview writes its PNGs under ASan: sanitized builds link the writer in, as before the plugin.
  target_sources(fovea_image_io PRIVATE image_writer_plugin.cpp)
  target_link_libraries(fovea_image_io PRIVATE PkgConfig::OIIO)
  target_compile_definitions(fovea_image_io PRIVATE FOVEA_IMAGE_WRITER_LINKED)
else()
  add_library(fovea_image_writer MODULE image_writer_plugin.cpp)
  target_link_libraries(fovea_image_writer PRIVATE PkgConfig::OIIO)
  target_include_directories(fovea_image_writer PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(fovea_image_writer PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/fovea PREFIX "lib")
  install(TARGETS fovea_image_writer LIBRARY DESTINATION lib/fovea)
  # The tools that write images need the plugin built (it is not linked).
  add_dependencies(fovea_image_io fovea_image_writer)
endif()
