# A project outside speclink's tree that uses the installed library:
#   cmake --install build --prefix /opt/speclink
#   cmake -S examples/cmake-consumer -B consumer-build -DCMAKE_PREFIX_PATH=/opt/speclink
#   cmake --build consumer-build && consumer-build/consumer data/pcl/bun0.pcd
# A program that reads PCD files (or fills holes) loads the install's libspeclink_pcl.so, where
# the package config says it is, when it first needs it.
cmake_minimum_required(VERSION 3.25)
# C as well as C++: speclink's dependency PCL loads VTK's config, which needs MPI::MPI_C.
project(speclink_consumer LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(speclink 0.1 REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE speclink::speclink)
