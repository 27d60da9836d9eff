# CANARY_SANITIZE: a comma-separated list of sanitizers for every target of
# the build, e.g. -DCANARY_SANITIZE=address,undefined (scripts/build-sanitized
# builds build-asan/ so; scripts/test runs the C++ tests there). Undefined
# behaviour is fatal (-fno-sanitize-recover) so that a test fails on it
# instead of logging it.
#
# CANARY_FUZZ (clang only): also builds the fuzz targets of tests/fuzz/, so
# one tree serves both.
set(CANARY_SANITIZE "" CACHE STRING
  "Sanitizers for every target, e.g. address,undefined (empty: none)")
option(CANARY_FUZZ "Build the libFuzzer targets (clang, with CANARY_SANITIZE)" OFF)
if(CANARY_SANITIZE)
  set(canary_sanitize_flags -fsanitize=${CANARY_SANITIZE} -fno-omit-frame-pointer)
  if(CANARY_SANITIZE MATCHES "undefined")
    list(APPEND canary_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  if(CANARY_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      message(FATAL_ERROR "CANARY_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
    endif()
  endif()
  add_compile_options(${canary_sanitize_flags})
  add_link_options(${canary_sanitize_flags})
  message(STATUS "Sanitizers: ${CANARY_SANITIZE}, fuzz targets: ${CANARY_FUZZ}")
elseif(CANARY_FUZZ)
  message(FATAL_ERROR "CANARY_FUZZ needs CANARY_SANITIZE (e.g. address,undefined)")
endif()

# Called after every target exists. The sanitizer tree builds at -O0 (at -O1
# the instrumented Beast code took about three times as long to compile: 351
# s against 120 s for robot_link_client.cc with clang 14), except the
# algorithms, which the end-to-end programs spend their time in. The
# robustness tests' own binary is only the harness: it starts the station
# and simulator, which this tree instruments, and talks to them as a client
# over loopback; it is built without instrumentation. (The other end-to-end
# and the mission tests are not built here: tests/CMakeLists.txt.)
function(canary_tune_sanitizer_tree)
  if(NOT CANARY_SANITIZE)
    return()
  endif()
  target_compile_options(canary_mapping PRIVATE -O1)
  foreach(t canary_test_support robustness_test)
    if(TARGET ${t})  # robustness_test: only with CANARY_UNIT_TESTS.
      target_compile_options(${t} PRIVATE -fno-sanitize=all)
    endif()
  endforeach()
  # No test here runs the offline tools (their inputs are fuzzed:
  # tests/fuzz/); scripts/build-sanitized builds them when named.
  foreach(t canary-replay canary-slam canary-gasmap canary-features
            canary-calibrate)
    set_target_properties(${t} PROPERTIES EXCLUDE_FROM_ALL ON)
  endforeach()
endfunction()
