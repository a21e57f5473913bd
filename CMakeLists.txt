cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's CMake config loads VTK's, which needs MPI::MPI_C.
project(speclink VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPECLINK_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SPECLINK_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(SPECLINK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SPECLINK_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(SPECLINK_NATIVE "Compile the ray-traversal hot paths for this machine's CPU" ON)
set(SPECLINK_PYTHON AUTO CACHE STRING
    "The Python module: AUTO (when pybind11 is found), ON (required) or OFF")
set_property(CACHE SPECLINK_PYTHON PROPERTY STRINGS AUTO ON OFF)
set(SPECLINK_MPI AUTO CACHE STRING
    "mpirun -n N speclink render: AUTO (when MPI's C API and mpiexec are found), ON (required) or OFF")
set_property(CACHE SPECLINK_MPI PROPERTY STRINGS AUTO ON OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The checked builds (sanitizers, fuzzing) compile at -O1 with line tables only (-g1): about
# half the compile time of -O2 -g, and every report still names file and line.
if(SPECLINK_SANITIZE OR SPECLINK_FUZZ)
  set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O1 -g1 -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g1 -DNDEBUG")
endif()

# Warnings and sanitizer flags, applied to our own targets only.
add_library(speclink_options INTERFACE)
target_compile_options(speclink_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                  -Wno-missing-field-initializers)
if(SPECLINK_SANITIZE)
  target_compile_options(speclink_options INTERFACE -fsanitize=address,undefined
                                                    -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(speclink_options INTERFACE -fsanitize=address,undefined)
endif()
if(SPECLINK_FUZZ)
  target_compile_options(speclink_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(speclink_options INTERFACE -fsanitize=address,undefined)
endif()

# --- dependencies (Debian 12 packages; see scripts/setup.sh) ---
find_package(MPI REQUIRED COMPONENTS C)  # must precede PCL: VTK's config needs MPI::MPI_C
# speclink's own use of MPI (apps/speclink/render_mpi.cpp): the C API, and mpiexec for the tests.
set(SPECLINK_HAVE_MPI OFF)
if(NOT SPECLINK_MPI STREQUAL "OFF")
  if(MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
    set(SPECLINK_HAVE_MPI ON)
  elseif(SPECLINK_MPI STREQUAL "ON")
    message(FATAL_ERROR "SPECLINK_MPI=ON, but MPI's C API or mpiexec was not found "
                        "(package mpi-default-dev, mpi-default-bin)")
  endif()
endif()
message(STATUS "speclink: mpirun -n N speclink render: ${SPECLINK_HAVE_MPI}")
find_package(PCL 1.13 REQUIRED COMPONENTS common io search kdtree features surface)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
# FLANN's C++ API is header-only and needs only lz4 (its pkg-config file asks for hdf5 too).
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)
find_library(LZ4_LIBRARY lz4 REQUIRED)
add_library(speclink_flann INTERFACE)
target_include_directories(speclink_flann SYSTEM INTERFACE ${FLANN_INCLUDE_DIR})
target_link_libraries(speclink_flann INTERFACE ${LZ4_LIBRARY})

include(GNUInstallDirs)
add_subdirectory(lib)
add_subdirectory(apps)
if(SPECLINK_BUILD_TESTS OR SPECLINK_BUILD_BENCH OR SPECLINK_FUZZ)
  enable_testing()
  add_subdirectory(tests)
endif()
# An instrumented module cannot be loaded into an uninstrumented interpreter.
if(SPECLINK_PYTHON STREQUAL "ON" OR
   (SPECLINK_PYTHON STREQUAL "AUTO" AND NOT SPECLINK_SANITIZE AND NOT SPECLINK_FUZZ))
  add_subdirectory(python)
endif()
include(cmake/install.cmake)
