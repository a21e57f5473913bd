file(GLOB speclink_app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_executable(speclink ${speclink_app_sources})
target_link_libraries(speclink PRIVATE speclink::speclink speclink_options nlohmann_json::nlohmann_json)
# `speclink accuracy` runs scripts/plot_accuracy.py for its plot.
target_compile_definitions(speclink PRIVATE SPECLINK_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
