set(SPECLINK_DATA_DIR ${PROJECT_SOURCE_DIR}/data)
set(SPECLINK_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

if(SPECLINK_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  add_executable(speclink_tests ${test_sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_paths.cpp)
  target_link_libraries(speclink_tests PRIVATE speclink::speclink speclink_view speclink_options
                                               GTest::gtest GTest::gtest_main speclink_flann
                                               nlohmann_json::nlohmann_json PNG::PNG)
  target_include_directories(speclink_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(speclink_tests PRIVATE
    SPECLINK_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SPECLINK_DATA_DIR="${SPECLINK_DATA_DIR}"
    SPECLINK_TEST_DATA_DIR="${SPECLINK_TEST_DATA_DIR}" SPECLINK_CLI="$<TARGET_FILE:speclink>")
  # The mpirun tests (apps/cli_render_mpi_test.cpp) skip, saying so, in a build without MPI.
  if(SPECLINK_HAVE_MPI)
    target_compile_definitions(speclink_tests PRIVATE SPECLINK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  else()
    target_compile_definitions(speclink_tests PRIVATE SPECLINK_MPIEXEC="")
  endif()
  add_dependencies(speclink_tests speclink)
  # The headers nearly every test file includes, parsed once (about a fifth of the tests'
  # compile time at -O0).
  target_precompile_headers(speclink_tests PRIVATE <gtest/gtest.h> <algorithm> <cmath>
                            <cstdint> <filesystem> <fstream> <random> <string> <vector>
                            <glm/geometric.hpp>)
  # Under the sanitizers the tests' own code is compiled without optimization (the library keeps
  # -O1): it is half of that build's compile time, and little of the tests' run time.
  if(SPECLINK_SANITIZE)
    target_compile_options(speclink_tests PRIVATE -O0)
  endif()
  # Labels, for `ctest -L` / `-LE`: `statistical`, the tests that estimate by sampling (the
  # integrator's, the render loop's, the light tracer's and the environment's in renders, and
  # the normals' accuracy sweep over noisy surfaces and the scans and depth frames they are scored
  # on: minutes under the sanitizers), and `all_scenes`, the test that builds every example
  # scene (the raw-scan bunnies' normals and splats). make sanitize leaves both out; make test
  # runs every test.
  # Each list is a --gtest_filter pattern.
  set(SPECLINK_STATISTICAL_TESTS
      "Integrator.*:Render.*:LightTracer.*:EnvironmentRender.*:NormalsAutoScale.AtLeastAsGoodAsTheBestFixedK:NormalsAutoScale.RawScansAtLeastAsGoodAsTheBestFixedK:NormalsAutoScale.DepthCameraPlane:NormalsAutoScale.DepthCameraCurves")
  set(SPECLINK_ALL_SCENES_TESTS "SceneFile.EveryExampleSceneLoads")
  # The unlabelled tests: one ctest test per GoogleTest test, or, under the sanitizers, one per
  # suite (tests/suite_tests.cmake: the same tests, a third fewer seconds spent starting them).
  if(SPECLINK_SANITIZE)
    set(suites_file ${CMAKE_CURRENT_BINARY_DIR}/speclink_suites.cmake)
    file(GENERATE OUTPUT ${suites_file} CONTENT
"set(SUITE_EXE [==[$<TARGET_FILE:speclink_tests>]==])
set(SUITE_EXCLUDE [==[${SPECLINK_STATISTICAL_TESTS}:${SPECLINK_ALL_SCENES_TESTS}]==])
include([==[${CMAKE_CURRENT_SOURCE_DIR}/suite_tests.cmake]==])
")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${suites_file})
  else()
    gtest_discover_tests(speclink_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
      TEST_FILTER "-${SPECLINK_STATISTICAL_TESTS}:${SPECLINK_ALL_SCENES_TESTS}")
  endif()
  gtest_discover_tests(speclink_tests DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 600 LABELS statistical TEST_FILTER "${SPECLINK_STATISTICAL_TESTS}")
  gtest_discover_tests(speclink_tests DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 600 LABELS all_scenes TEST_FILTER "${SPECLINK_ALL_SCENES_TESTS}")
  # No inline function compiled both with the native flags and without them (lib/CMakeLists.txt).
  if(SPECLINK_NATIVE_OBJECTS)
    add_test(NAME NativeCode.NoInlineFunctionCompiledBothWays
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/native_code_test.sh
                     $<TARGET_FILE:speclink_lib> ${SPECLINK_NATIVE_OBJECTS} --
                     $<TARGET_OBJECTS:speclink_tests> $<TARGET_OBJECTS:speclink>
             COMMAND_EXPAND_LISTS)
  endif()
endif()

# The benchmark programs are not part of `all` (make test does not build them): the target
# `benchmarks` builds them (make bench).
if(SPECLINK_BUILD_BENCH AND NOT SPECLINK_SANITIZE AND NOT SPECLINK_FUZZ)
  find_package(benchmark REQUIRED)
  add_custom_target(benchmarks)
  file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*_bench.cpp)
  foreach(src ${bench_sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} EXCLUDE_FROM_ALL ${src})
    add_dependencies(benchmarks ${name})
    target_link_libraries(${name} PRIVATE speclink::speclink speclink_options benchmark::benchmark
                                          speclink_flann ${PCL_LIBRARIES} embree)
    target_include_directories(${name} SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${name} PRIVATE ${PCL_DEFINITIONS}
                                               SPECLINK_DATA_DIR="${SPECLINK_DATA_DIR}"
                                               SPECLINK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endforeach()
endif()

if(SPECLINK_FUZZ)
  # speclink_fuzzers: every fuzz target (and the library), without the CLI (make fuzz).
  add_custom_target(speclink_fuzzers)
  file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/*_fuzz.cpp)
  foreach(src ${fuzz_sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE speclink::speclink speclink_options)
    if(name STREQUAL "solve_request_fuzz")  # speclink view's request parser (apps/)
      target_link_libraries(${name} PRIVATE speclink_view)
    endif()
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(speclink_fuzzers ${name})
  endforeach()
endif()
