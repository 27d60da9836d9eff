# The layers' rules, checked on the includes of every source file under
# ROOT (the source tree; a test points it at violation/ too, which must fail).
# Run: cmake -DROOT=<dir> -P check_layers.cmake
#
# Dependencies point one way: common <- mapping <- robot-link / storage <-
# server, and inside server/: net, auth and workers at the bottom, core
# above workers, views (the JSON of core's and the workers' types) above
# core, api above net, auth, core and views, link above net and core, live
# above net, core, views and link (the robots it shows), the station (app)
# on top. mapping/ is pure algorithm (no sockets, files,
# SQL, JSON, clocks or threads; its tools/ and tests may); server/core/ speaks
# neither HTTP nor JSON.
if(NOT ROOT)
  message(FATAL_ERROR "check_layers: ROOT not set")
endif()

# Each rule: a folder, the regular expression its includes must not match.
set(rules
  "common|#include \"(mapping|robot-link|storage|server|sim)/"
  "mapping|#include \"(robot-link|storage|server|sim)/"
  "mapping|#include <(boost/beast|boost/asio|nlohmann|sqlite3|thread>|mutex>|fstream>|chrono>)"
  "robot-link|#include \"(storage|server|sim)/"
  "storage|#include \"(robot-link|server|sim)/"
  "server/net|#include \"(mapping|storage|server/(auth|api|app|core|link|live|views|workers))/"
  "server/auth|#include \"server/(net|api|app|core|link|live|views|workers)/"
  "server/auth|#include <(boost/beast|boost/asio|nlohmann)"
  "server/api|#include \"server/(app|link|live)/"
  "server/workers|#include \"server/(net|auth|api|app|core|link|live|views)/"
  "server/workers|#include <(boost/beast|boost/asio|nlohmann)"
  "server/link|#include \"server/(auth|api|app|live|views)/"
  "server/live|#include \"server/(auth|api|app|workers)/"
  "server/views|#include \"server/(net|auth|api|app|link|live)/"
  "server/core|#include \"server/(net|auth|api|app|link|live|views)/"
  "server/core|#include <(boost/beast|boost/asio|nlohmann)")

set(violations 0)
set(checked 0)
foreach(rule IN LISTS rules)
  string(FIND "${rule}" "|" bar)
  string(SUBSTRING "${rule}" 0 ${bar} folder)
  math(EXPR start "${bar} + 1")
  string(SUBSTRING "${rule}" ${start} -1 pattern)
  file(GLOB_RECURSE sources "${ROOT}/${folder}/*.cc" "${ROOT}/${folder}/*.h")
  foreach(source IN LISTS sources)
    file(RELATIVE_PATH relative "${ROOT}" "${source}")
    # mapping's command-line tools, its test helpers and every test may use
    # files, clocks and threads.
    if(folder STREQUAL "mapping" AND pattern MATCHES "boost/beast" AND
       relative MATCHES "(^mapping/(tools|testing)/|_test\\.cc$)")
      continue()
    endif()
    math(EXPR checked "${checked} + 1")
    file(STRINGS "${source}" includes REGEX "^#include ")
    foreach(line IN LISTS includes)
      if(line MATCHES "${pattern}")
        message(SEND_ERROR "${relative}: '${line}' crosses a layer (${folder} must not match ${pattern})")
        math(EXPR violations "${violations} + 1")
      endif()
    endforeach()
  endforeach()
endforeach()
if(checked EQUAL 0)
  message(FATAL_ERROR "check_layers: no sources under ${ROOT}")
endif()
message(STATUS "check_layers: ${checked} file checks, ${violations} violations")
