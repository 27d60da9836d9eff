# CANARY_SANITIZE: a comma-separated list of sanitizers for every target of
# the build, e.g. -DCANARY_SANITIZE=address,undefined (scripts/test builds
# build-asan/ so and runs the C++ tests there). Undefined behaviour is fatal
# (-fno-sanitize-recover) so that a test fails on it instead of logging it.
set(CANARY_SANITIZE "" CACHE STRING
  "Sanitizers for every target, e.g. address,undefined (empty: none)")
if(CANARY_SANITIZE)
  set(canary_sanitize_flags -fsanitize=${CANARY_SANITIZE} -fno-omit-frame-pointer)
  if(CANARY_SANITIZE MATCHES "undefined")
    list(APPEND canary_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${canary_sanitize_flags})
  add_link_options(${canary_sanitize_flags})
  message(STATUS "Sanitizers: ${CANARY_SANITIZE}")
endif()
