# One static library (target speclink::speclink, file libspeclink.a). Sources are found by
# glob, so a new concept file pair only needs to be created. Only io/pcd.cpp, cloud/pcl_baseline.cpp and cloud/hole_fill.cpp include PCL headers.
file(GLOB_RECURSE speclink_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.cpp)
add_library(speclink_lib STATIC ${speclink_sources})
add_library(speclink::speclink ALIAS speclink_lib)
target_include_directories(speclink_lib PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The private dependencies a consumer links too (a static library's) are found by the installed
# package config (cmake/speclinkConfig.cmake.in); the build-only ones (warnings, header-only
# libraries) are not exported.
target_link_libraries(speclink_lib
  PUBLIC glm::glm Eigen3::Eigen TBB::tbb
  PRIVATE embree OpenEXR::OpenEXR PNG::PNG ${PCL_LIBRARIES}
  PRIVATE $<BUILD_INTERFACE:speclink_options> $<BUILD_INTERFACE:speclink_flann>
          $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> $<INSTALL_INTERFACE:speclink::lz4>)
target_include_directories(speclink_lib SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(speclink_lib PRIVATE ${PCL_DEFINITIONS})
set_target_properties(speclink_lib PROPERTIES OUTPUT_NAME speclink POSITION_INDEPENDENT_CODE ON
                                              EXPORT_NAME speclink)

# The splat traversal and shading are compiled for the build machine's instruction set (Embree
# dispatches to it at run time; plain x86-64 is SSE2): 5-10 % more splat throughput
# (docs/benchmarks.md). Only they are: they define every inline function they compile that no
# other source uses (geometry/splat_layout.h), so that no inline function is compiled with these
# flags in one translation unit and without them in another (the NativeCode test checks the
# objects). They include no Eigen or PCL header, whose layouts would no longer match the
# precompiled libraries (a -march build of the whole library crashes in PCL's Poisson).
# SPECLINK_NATIVE=OFF builds a binary that runs on any x86-64.
set(SPECLINK_NATIVE_SOURCES speclink/geometry/splat_traversal.cpp
                            speclink/geometry/splat_shading.cpp)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native SPECLINK_HAS_MARCH_NATIVE)
if(SPECLINK_NATIVE AND SPECLINK_HAS_MARCH_NATIVE)
  set_source_files_properties(${SPECLINK_NATIVE_SOURCES}
                              PROPERTIES COMPILE_OPTIONS "-march=native;-ffp-contract=off")
  # For the NativeCode test: the archive members built with these flags.
  set(SPECLINK_NATIVE_OBJECTS "")
  foreach(src ${SPECLINK_NATIVE_SOURCES})
    get_filename_component(name ${src} NAME)
    list(APPEND SPECLINK_NATIVE_OBJECTS "${name}.o")
  endforeach()
  set(SPECLINK_NATIVE_OBJECTS ${SPECLINK_NATIVE_OBJECTS} PARENT_SCOPE)
endif()
