file(GLOB speclink_app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_executable(speclink_cli ${speclink_app_sources})
set_target_properties(speclink_cli PROPERTIES OUTPUT_NAME speclink)
target_link_libraries(speclink_cli PRIVATE speclink::speclink speclink_options nlohmann_json::nlohmann_json)
