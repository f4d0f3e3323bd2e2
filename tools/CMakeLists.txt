# SPDX-License-Identifier: GPL-3.0-or-later
# The shared piece of every tool: parameter declarations (CLI11 + JSON),
# the common main, reports and atomic file handling.
add_library(fovea_cli STATIC
  common/params.cpp
  common/parse_errors.cpp
  common/tool.cpp
  common/files.cpp
  common/step.cpp
  common/memory_budget.cpp
  common/nan_policy.cpp
)
target_link_libraries(fovea_cli PUBLIC fovea_resample nlohmann_json::nlohmann_json PRIVATE CLI11::CLI11)
add_dependencies(fovea_cli fovea_version)

# ITK and OpenImageIO each live in their own folder (ITK_USE_FILE applies to a
# whole directory); OpenImageIO only in a plugin loaded when an image is written (image_io/).
add_subdirectory(volume_io)
add_subdirectory(image_io)

function(fovea_tool name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  install(TARGETS ${name} RUNTIME DESTINATION bin)
endfunction()

fovea_tool(fovea-volume-info volume_info.cpp fovea_volume_io)
fovea_tool(fovea-volume-convert volume_convert.cpp fovea_volume_io)
fovea_tool(fovea-volume-compare volume_compare.cpp fovea_volume_io)
add_library(fovea_projection_tools STATIC projection_options.cpp spectrum_cache.cpp wavelet_stream.cpp)
target_link_libraries(fovea_projection_tools PUBLIC fovea_fvr fovea_cli)

# Each tool's parameters and compute as a Step (common/step.hpp): its
# executable and the pipeline runner link the same code.
# --method auto's analysis, shared by resample-iso and rotate-scaled.
add_library(fovea_spectrum_choice STATIC spectrum_model_choice.cpp)
target_link_libraries(fovea_spectrum_choice PUBLIC fovea_cli fovea_resample)
add_library(fovea_label_map STATIC label_map.cpp)
target_link_libraries(fovea_label_map PUBLIC fovea_volume_io fovea_resample)
add_library(fovea_volume_steps STATIC resample_iso_step.cpp)
target_link_libraries(fovea_volume_steps PUBLIC fovea_volume_io fovea_spectrum_choice fovea_label_map)
add_library(fovea_image_steps STATIC phantom_step.cpp fvr_project_step.cpp wavelet_preview_step.cpp check_image_step.cpp)
target_link_libraries(fovea_image_steps PUBLIC fovea_projection_tools fovea_image_io fovea_volume_io)

fovea_tool(fovea-phantom phantom.cpp fovea_image_steps)
fovea_tool(resample-iso resample_iso.cpp fovea_volume_steps)
fovea_tool(fvr-project fvr_project.cpp fovea_image_steps)
fovea_tool(wavelet-preview wavelet_preview.cpp fovea_image_steps)
fovea_tool(fovea-check-image check_image.cpp fovea_image_steps)
add_library(fovea_gradient_steps STATIC gradient_shade_step.cpp)
target_link_libraries(fovea_gradient_steps PUBLIC fovea_fvr fovea_image_io fovea_volume_io)
fovea_tool(gradient-shade gradient_shade.cpp fovea_gradient_steps)
add_library(fovea_rotate_step STATIC rotate_scaled_step.cpp)
target_link_libraries(fovea_rotate_step PUBLIC fovea_volume_io fovea_spectrum_choice fovea_label_map)
fovea_tool(rotate-scaled rotate_scaled.cpp fovea_rotate_step)
