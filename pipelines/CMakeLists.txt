# SPDX-License-Identifier: GPL-3.0-or-later
# The pipeline runner: specs chaining the tools' Steps in memory.
add_library(fovea_pipeline STATIC step_registry.cpp pipeline_spec.cpp pipeline_run.cpp snakemake_export.cpp)
target_link_libraries(fovea_pipeline PUBLIC fovea_volume_steps fovea_image_steps fovea_gradient_steps fovea_rotate_step)
add_dependencies(fovea_pipeline fovea_version)

add_executable(fovea-pipeline fovea_pipeline.cpp)
target_link_libraries(fovea-pipeline PRIVATE fovea_pipeline CLI11::CLI11)
set_target_properties(fovea-pipeline PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
install(TARGETS fovea-pipeline RUNTIME DESTINATION bin)

# The shipped specs, their schema and data: installed into share/fovea/pipelines, and copied to the
# same place under the build tree, where `fovea-pipeline run NAME` finds them beside bin/.
file(GLOB FOVEA_SHIPPED_SPECS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.json)
file(GLOB FOVEA_SHIPPED_DATA CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/data/*)
set(FOVEA_SHARE_PIPELINES ${CMAKE_BINARY_DIR}/share/fovea/pipelines)
set(copies)
foreach(file ${FOVEA_SHIPPED_SPECS} ${FOVEA_SHIPPED_DATA})
  file(RELATIVE_PATH relative ${CMAKE_CURRENT_SOURCE_DIR} ${file})
  add_custom_command(OUTPUT ${FOVEA_SHARE_PIPELINES}/${relative}
                     COMMAND ${CMAKE_COMMAND} -E copy ${file} ${FOVEA_SHARE_PIPELINES}/${relative} DEPENDS ${file})
  list(APPEND copies ${FOVEA_SHARE_PIPELINES}/${relative})
endforeach()
add_custom_target(fovea_shipped_specs ALL DEPENDS ${copies})
install(FILES ${FOVEA_SHIPPED_SPECS} DESTINATION share/fovea/pipelines)
install(FILES ${FOVEA_SHIPPED_DATA} DESTINATION share/fovea/pipelines/data)
