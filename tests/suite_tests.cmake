# Run by ctest (a TEST_INCLUDE_FILES script, tests/CMakeLists.txt): registers one test per
# GoogleTest suite of SUITE_EXE, each running that suite's tests in one process, less the tests
# matching the --gtest_filter pattern SUITE_EXCLUDE. The sanitizer build uses it: there a test
# process takes about 0.4 s to start, which over one process per test was a third of the run.
execute_process(COMMAND "${SUITE_EXE}" --gtest_list_tests "--gtest_filter=-${SUITE_EXCLUDE}"
                OUTPUT_VARIABLE listing ERROR_VARIABLE listing_error RESULT_VARIABLE rc
                TIMEOUT 60)
if(NOT rc EQUAL 0)
  # A listing that fails is a failing test, not a suite that silently runs nothing.
  add_test(speclink_tests.list "${SUITE_EXE}" --gtest_list_tests)
  return()
endif()
# One list entry per line; a ';' in a parameter's printed value would split an entry.
string(REPLACE ";" "," listing "${listing}")
string(REPLACE "\n" ";" lines "${listing}")
set(count 0)
foreach(line IN LISTS lines)
  # A suite's line starts in column 0 and ends its name with '.'; its tests' lines are indented.
  if(line MATCHES "^([A-Za-z0-9_/]+)\\.")
    set(suite "${CMAKE_MATCH_1}")
    add_test("${suite}" "${SUITE_EXE}" "--gtest_filter=${suite}.*:-${SUITE_EXCLUDE}")
    set_tests_properties("${suite}" PROPERTIES TIMEOUT 600)
    math(EXPR count "${count} + 1")
  endif()
endforeach()
if(count EQUAL 0)
  add_test(speclink_tests.no_suites "${CMAKE_COMMAND}" -E false)
endif()
