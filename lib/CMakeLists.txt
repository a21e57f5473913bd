# One static library; sources are found by glob so that a new concept file pair only needs
# to be created. Only io/pcd.cpp and cloud/pcl_baseline.cpp include PCL headers.
file(GLOB_RECURSE speclink_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_library(speclink STATIC ${speclink_sources})
add_library(speclink::speclink ALIAS speclink)
target_include_directories(speclink PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(speclink
  PUBLIC glm::glm Eigen3::Eigen TBB::tbb
  PRIVATE embree
  PRIVATE speclink_options speclink_flann ${PCL_LIBRARIES})
target_include_directories(speclink SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(speclink PRIVATE ${PCL_DEFINITIONS})
set_target_properties(speclink PROPERTIES POSITION_INDEPENDENT_CODE ON)
