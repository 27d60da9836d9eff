include(GoogleTest)
# canary_add_test(NAME name SOURCES a_test.cc ... LIBS target ...)
# One GoogleTest executable, registered test by test with CTest.
function(canary_add_test)
  # WHOLE_SUITES: suites run as one ctest entry, one process, so a costly
  # SetUpTestSuite (a whole simulated mission) runs once, not once per test.
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS;WHOLE_SUITES" ${ARGN})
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
