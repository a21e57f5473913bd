# One static library (target speclink::speclink, file libspeclink.a). Sources are found by
# glob, so a new concept file pair only needs to be created. Only io/pcd.cpp, cloud/pcl_baseline.cpp and cloud/hole_fill.cpp include PCL headers.
file(GLOB_RECURSE speclink_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_library(speclink_lib STATIC ${speclink_sources})
add_library(speclink::speclink ALIAS speclink_lib)
target_include_directories(speclink_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(speclink_lib
  PUBLIC glm::glm Eigen3::Eigen TBB::tbb
  PRIVATE embree OpenEXR::OpenEXR PNG::PNG
  PRIVATE speclink_options speclink_flann nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_include_directories(speclink_lib SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(speclink_lib PRIVATE ${PCL_DEFINITIONS})
set_target_properties(speclink_lib PROPERTIES OUTPUT_NAME speclink POSITION_INDEPENDENT_CODE ON)
