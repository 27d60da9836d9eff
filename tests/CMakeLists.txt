add_library(canary_test_support STATIC
  support/durability.cc
  support/station_process.cc)
target_include_directories(canary_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_test_support
  PUBLIC Boost::headers Boost::system Threads::Threads
  PRIVATE canary_common SQLite::SQLite3 nlohmann_json::nlohmann_json
          canary_warnings)
target_compile_definitions(canary_test_support PRIVATE
  CANARY_TEST_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  CANARY_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# End-to-end tests of the station facing hostile input and a failing disk
# (malformed HTTP and frames, slowloris, oversized payloads, TLS, a full
# disk). They run where the unit tests run: in the sanitizer tree, where a
# memory error in the station's input handling would show, when scripts/test
# builds it, and in build/ otherwise (CANARY_UNIT_TESTS; running them in both
# took 80 s of the Release tests' time and 16 s of its build).
if(CANARY_UNIT_TESTS)
  canary_add_test(NAME robustness_test END_TO_END
    SOURCES integration/http_robustness_test.cc
            integration/station_robustness_test.cc integration/tls_test.cc
            integration/storage_failure_test.cc
    LIBS canary_test_support canary_sim_world canary_common canary_server
         SQLite::SQLite3 nlohmann_json::nlohmann_json)
  add_dependencies(robustness_test canary-station canary-sim)
endif()

# End-to-end tests of the real programs over loopback that test what they
# do, not how they survive: access control, the robot link protocol, the
# alarm history, the mission API, the SLAM, gas-map and calibration tools.
# The Release tree runs them; the sanitizer tree runs the same code through
# the in-process tests of every layer (server/*/..._test.cc) and the
# robustness tests above, which is where its time pays (docs/BENCHMARKS.md:
# these took half the sanitizer tree's test time).
if(NOT CANARY_SANITIZE)
  canary_add_test(NAME integration_test END_TO_END
    SOURCES integration/robot_link_v1_test.cc
            integration/access_control_test.cc integration/slam_tool_test.cc
            integration/gasmap_tool_test.cc integration/alarm_history_test.cc
            integration/mission_api_test.cc integration/calibrate_tool_test.cc
    LIBS canary_test_support canary_sim_world canary_common canary_server
         SQLite::SQLite3 nlohmann_json::nlohmann_json
    # One station for the suite, and no other export running while it looks
    # for left-over spool files.
    WHOLE_SUITES AlarmHistoryTest MissionApiTest)
  # The end-to-end tests run the binaries.
  add_dependencies(integration_test canary-station canary-sim canary-replay
    canary-slam canary-gasmap canary-calibrate)
endif()

# Missions in real time: simulated robot teams, link outages and station
# restarts, a real log replayed at speed, SIGKILL in a warning storm. They
# judge what the station achieves in time (maps from poses interpolated as
# scans arrive, every reading delivered before a deadline), so they run in
# the Release tree only: under the sanitizers the programs run several times
# slower and these tests failed for that alone.
if(NOT CANARY_SANITIZE)
  canary_add_test(NAME mission_test END_TO_END
    SOURCES integration/station_sim_test.cc integration/station_link_test.cc
            integration/replay_test.cc integration/crash_test.cc
            integration/site_frame_test.cc integration/mission_control_test.cc
            integration/site_3d_mission_test.cc
            integration/gas_sensor_mission_test.cc
    LIBS canary_test_support canary_sim_world canary_common canary_server
         SQLite::SQLite3 nlohmann_json::nlohmann_json
    WHOLE_SUITES MissionTest PlantMissionTest MissionControlTest
                 Site3dMissionTest GasSensorMissionTest)
  add_dependencies(mission_test canary-station canary-sim canary-replay
    canary-calibrate)
  target_compile_definitions(mission_test PRIVATE
    CANARY_EXPECTED_VERSION="${CANARY_VERSION}")
endif()

# Dashboard in real Chromium, driven by playwright-core (see tests/browser).
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME browser.dashboard
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/browser/dashboard.test.mjs)
  set_tests_properties(browser.dashboard PROPERTIES
    ENVIRONMENT "CANARY_BIN_DIR=${PROJECT_BINARY_DIR}/bin;CANARY_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 300
    # Longest test: start it first so it overlaps the others.
    COST 1000
    # One Chromium at a time: two software-rendered pages starve each other.
    RESOURCE_LOCK chromium)
  add_test(NAME browser.view3d
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/browser/view3d.test.mjs)
  set_tests_properties(browser.view3d PROPERTIES
    ENVIRONMENT "CANARY_BIN_DIR=${PROJECT_BINARY_DIR}/bin;CANARY_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 240
    COST 900
    RESOURCE_LOCK chromium)
  add_test(NAME browser.sensors
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/browser/sensors.test.mjs)
  set_tests_properties(browser.sensors PROPERTIES
    ENVIRONMENT "CANARY_BIN_DIR=${PROJECT_BINARY_DIR}/bin;CANARY_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 240
    COST 600
    RESOURCE_LOCK chromium)
  # Robot link schemas: hand-written samples, then real captured traffic.
  add_test(NAME schema.samples
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/schema/schema_samples.test.mjs)
  add_test(NAME schema.robot_link
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/schema/robot_link_schema.test.mjs)
  set_tests_properties(schema.samples schema.robot_link PROPERTIES
    ENVIRONMENT "CANARY_BIN_DIR=${PROJECT_BINARY_DIR}/bin;CANARY_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  set_tests_properties(schema.samples PROPERTIES TIMEOUT 60)
  set_tests_properties(schema.robot_link PROPERTIES TIMEOUT 180 COST 500)
  # The dashboard's modules that never touch the page, under node alone (tests/web/).
  add_test(NAME web.store
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/web/store.test.mjs)
  add_test(NAME web.format
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/web/format.test.mjs)
  add_test(NAME web.geo
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/web/geo.test.mjs)
  add_test(NAME web.mgrs
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/web/mgrs.test.mjs)
  add_test(NAME web.gas_levels
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/web/gas_levels.test.mjs)
  set_tests_properties(web.store web.format web.geo web.mgrs web.gas_levels PROPERTIES TIMEOUT 60)
  # A robot written from docs/robot-link.md alone, against real stations: the document is the
  # contract (tests/conformance/).
  add_test(NAME conformance.robot_link
    COMMAND ${NODE_EXECUTABLE} --test ${PROJECT_SOURCE_DIR}/tests/conformance/robot_link.test.mjs)
  set_tests_properties(conformance.robot_link PROPERTIES
    ENVIRONMENT "CANARY_BIN_DIR=${PROJECT_BINARY_DIR}/bin;CANARY_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 300
    COST 600
    # It times the acks on the wire (at most one per 100 ms, 70 ms allowed
    # for jitter): two slots of scripts/test's three, so that it never
    # shares the cores with two others (two acks came 67 ms apart so).
    PROCESSORS 2)
endif()

# The layers' include rules (tests/layers/check_layers.cmake), and the check
# itself failing on a tree that breaks them.
add_test(NAME layers.includes
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/tests/layers/check_layers.cmake)
add_test(NAME layers.a_crossing_fails
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}/tests/layers/violation
          -P ${PROJECT_SOURCE_DIR}/tests/layers/check_layers.cmake)
set_tests_properties(layers.a_crossing_fails PROPERTIES
  PASS_REGULAR_EXPRESSION "mapping/gas/kernel.cc: '#include <thread>' crosses a layer.*server/core/alarm_service.h: '#include <nlohmann/json.hpp>' crosses a layer")

if(CANARY_FUZZ)
  add_subdirectory(fuzz)
endif()
