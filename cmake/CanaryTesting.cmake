include(GoogleTest)
# CANARY_UNIT_TESTS=OFF: the unit and in-process tests (every canary_add_test
# but the END_TO_END ones under tests/), and the end-to-end robustness tests
# (tests/CMakeLists.txt), are neither built nor registered here. scripts/test turns them off in build/ when the sanitizer tree,
# build-asan/, runs them: one tree for them is enough, and building and
# running them in both took about 3 of the clean-clone run's 21 minutes
# (docs/BENCHMARKS.md).
option(CANARY_UNIT_TESTS "Build and register the unit and in-process tests" ON)

# canary_add_test(NAME name SOURCES a_test.cc ... LIBS target ...
#                 [END_TO_END] [WHOLE_SUITES suite ...])
# One GoogleTest executable, registered test by test with CTest.
# END_TO_END: it starts the programs and talks to them (tests/).
function(canary_add_test)
  # WHOLE_SUITES: suites run as one ctest entry, one process, so a costly
  # SetUpTestSuite (a whole simulated mission) runs once, not once per test.
  cmake_parse_arguments(ARG "END_TO_END" "NAME" "SOURCES;LIBS;WHOLE_SUITES" ${ARGN})
  if(NOT ARG_END_TO_END AND NOT CANARY_UNIT_TESTS)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  set_target_properties(${ARG_NAME} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock canary_warnings)
  # Where the binaries and the source tree (and ../shared beside it) are; the
  # environment may override both.
  target_compile_definitions(${ARG_NAME} PRIVATE
    CANARY_TEST_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
    CANARY_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(ARG_WHOLE_SUITES)
    set(exclude "")
    foreach(suite IN LISTS ARG_WHOLE_SUITES)
      string(APPEND exclude ":${suite}.*")
      add_test(NAME ${suite} COMMAND ${ARG_NAME} --gtest_filter=${suite}.*)
    endforeach()
    string(SUBSTRING "${exclude}" 1 -1 exclude)
    gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 30
      TEST_FILTER "-${exclude}")
  else()
    gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 30)
  endif()
endfunction()

# The libraries only unit tests link: left out with them.
function(canary_testing_library name)
  if(NOT CANARY_UNIT_TESTS)
    set_target_properties(${name} PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endfunction()
