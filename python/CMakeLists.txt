# The Python module `speclink` (pybind11): build/python/speclink/ holds the package (the pure
# Python layer copied from python/speclink/ and the compiled _speclink module), so that
# PYTHONPATH=build/python imports it. Tested by pytest through CTest (python/tests/).
#
# SPECLINK_PYTHON: AUTO (default) builds it when pybind11's headers are found and skips it (with
# a CTest test that says so) when they are not; once pybind11 is there, a missing Python header,
# numpy or pytest is an error naming the Debian package (scripts/setup.sh installs them all).
# ON requires pybind11 too, OFF skips the module. Sanitizer and fuzzing builds skip it under AUTO
# (an instrumented module cannot be loaded into an uninstrumented interpreter).

find_path(SPECLINK_PYBIND11_INCLUDE_DIR pybind11/pybind11.h
          DOC "pybind11's headers (the Python module is skipped without them)")
if(NOT SPECLINK_PYBIND11_INCLUDE_DIR OR
   NOT EXISTS "${SPECLINK_PYBIND11_INCLUDE_DIR}/pybind11/pybind11.h")
  if(SPECLINK_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "SPECLINK_PYTHON=ON needs pybind11 (Debian: pybind11-dev)")
  endif()
  string(CONCAT skip_message "the speclink Python module is not built: pybind11 is not "
                "installed (Debian: pybind11-dev python3-pybind11; scripts/setup.sh installs "
                "them); its tests are skipped")
  message(STATUS "speclink Python module: off (no pybind11: Debian pybind11-dev)")
  if(SPECLINK_BUILD_TESTS)
    add_test(NAME python.skipped_no_pybind11
             COMMAND ${CMAKE_COMMAND} -E echo "${skip_message}")
    # CTest lists it as skipped, with the message in its output.
    set_tests_properties(python.skipped_no_pybind11 PROPERTIES
      SKIP_REGULAR_EXPRESSION "is not built")
  endif()
  return()
endif()

# The interpreter: the first of python3 on PATH and /usr/bin/python3 that imports numpy (Debian's
# python3-numpy, python3-pytest and python3-open3d are installed for /usr/bin/python3; a pyenv or
# virtualenv python3 first on PATH may lack them). -DPython3_EXECUTABLE=... overrides.
if(NOT DEFINED Python3_EXECUTABLE)
  find_program(SPECLINK_PATH_PYTHON3 python3)
  foreach(candidate ${SPECLINK_PATH_PYTHON3} /usr/bin/python3)
    if(EXISTS "${candidate}")
      execute_process(COMMAND "${candidate}" -c "import numpy" RESULT_VARIABLE numpy_missing
                      OUTPUT_QUIET ERROR_QUIET)
      if(numpy_missing EQUAL 0)
        set(Python3_EXECUTABLE "${candidate}" CACHE FILEPATH "The Python of the speclink module")
        break()
      endif()
    endif()
  endforeach()
endif()
if(NOT DEFINED Python3_EXECUTABLE)
  message(FATAL_ERROR "the speclink Python module needs a python3 with numpy (Debian: "
                      "python3-numpy; or -DSPECLINK_PYTHON=OFF)")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(NOT Python3_FOUND)
  message(FATAL_ERROR "the speclink Python module needs Python's headers for "
                      "${Python3_EXECUTABLE} (Debian: python3-dev; or -DSPECLINK_PYTHON=OFF)")
endif()
find_package(pybind11 2.6 CONFIG)
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "pybind11's headers are in ${SPECLINK_PYBIND11_INCLUDE_DIR} but not its "
                      "CMake package (Debian: pybind11-dev; or -DSPECLINK_PYTHON=OFF)")
endif()
message(STATUS "speclink Python module: on (${Python3_EXECUTABLE}, pybind11 ${pybind11_VERSION})")

set(package_dir ${CMAKE_BINARY_DIR}/python/speclink)
file(GLOB module_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no link-time optimization (the library is not built with it either).
pybind11_add_module(speclink_python MODULE NO_EXTRAS ${module_sources})
target_link_libraries(speclink_python PRIVATE speclink::speclink speclink_options)
target_include_directories(speclink_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The build tree's PCL module (speclink/io/pcl_module.h), which the module is never installed
# without.
target_compile_definitions(speclink_python PRIVATE
                           SPECLINK_PCL_MODULE_PATH="$<TARGET_FILE:speclink_pcl>")
set_target_properties(speclink_python PROPERTIES OUTPUT_NAME _speclink
                                                 LIBRARY_OUTPUT_DIRECTORY ${package_dir})

# The pure Python layer, copied at configure time (configure_file re-runs CMake when one changes).
file(GLOB package_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/speclink/*.py)
foreach(src ${package_sources})
  get_filename_component(name ${src} NAME)
  configure_file(${src} ${package_dir}/${name} COPYONLY)
endforeach()

if(SPECLINK_BUILD_TESTS)
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import pytest" RESULT_VARIABLE pytest_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(NOT pytest_missing EQUAL 0)
    message(FATAL_ERROR "the Python module's tests need pytest for ${Python3_EXECUTABLE} "
                        "(Debian: python3-pytest; or -DSPECLINK_PYTHON=OFF)")
  endif()
  # One CTest test per pytest file, so that ctest -j runs them side by side. No cache in the
  # source tree; each test makes and removes its own scratch folder (tests/conftest.py).
  file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(test_file ${python_tests})
    get_filename_component(name ${test_file} NAME_WE)
    add_test(NAME python.${name}
             COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider ${test_file}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties(python.${name} PROPERTIES
      TIMEOUT 600
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SPECLINK_DATA_DIR=${PROJECT_SOURCE_DIR}/data;SPECLINK_CLI=$<TARGET_FILE:speclink>;SPECLINK_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()
