# The server in layers, one target per folder; each links only the layers
# below it, so the linker keeps the direction: net and auth at the bottom,
# api above auth, the station (app) on top.

# net/: HTTP and WebSocket sessions, TLS, the listener, per-address limits
# (Beast, OpenSSL). Knows nothing of robots, alarms or the API.
add_library(canary_server_net
  net/http_message.cc
  net/http_session.cc
  net/connection_limit.cc
  net/listener.cc
  net/tls.cc
  net/websocket_session.cc)
target_include_directories(canary_server_net PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_net
  PUBLIC canary_common canary_transport Boost::headers Boost::system OpenSSL::SSL
         Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json canary_warnings)

# A WebSocketSession with a Beast client on loopback, in the test's own
# process (net/testing/websocket_pair.h), and the sessions' tests on it.
add_library(canary_server_net_testing STATIC net/testing/websocket_pair.cc)
target_link_libraries(canary_server_net_testing
  PUBLIC canary_server_net
  PRIVATE canary_warnings)
canary_testing_library(canary_server_net_testing)

canary_add_test(NAME server_net_test
  SOURCES net/websocket_session_test.cc net/tls_test.cc
          net/connection_limit_test.cc
  LIBS canary_server_net_testing)

# live/: the dashboards on /live and the frames to all of them; over net.
# views/: the JSON of the station's domain types, for the API and the live
# feed alike (over core; the one place they meet nlohmann).
add_library(canary_server_views views/json_views.cc views/mission_views.cc
  views/views_3d.cc)
target_include_directories(canary_server_views PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_views
  PUBLIC canary_common canary_mapping canary_robot_link_protocol canary_storage
         canary_server_core canary_server_workers nlohmann_json::nlohmann_json
  PRIVATE canary_warnings)

canary_add_test(NAME server_views_test
  SOURCES views/json_views_test.cc views/mission_views_test.cc
          views/views_3d_test.cc
  LIBS canary_server_views)

add_library(canary_server_live
  live/frames.cc
  live/live_display.cc
  live/live_feed.cc
  live/live_publisher.cc)
target_include_directories(canary_server_live PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_live
  PUBLIC canary_server_net canary_server_views canary_server_link
  PRIVATE canary_warnings)

canary_add_test(NAME server_live_test
  SOURCES live/frames_test.cc live/live_display_test.cc live/live_feed_test.cc
          live/live_publisher_test.cc
  LIBS canary_server_live canary_server_net_testing
       canary_server_core_testing)

# link/: the robot link: the open links, the limits before authentication
# and the hello deadline, the hello's check, each robot's sequence numbers;
# over net, the wire format and storage's records.
add_library(canary_server_link
  link/gas_link.cc
  link/hello_check.cc
  link/hello_handler.cc
  link/link_registry.cc
  link/link_service.cc
  link/robot_link_handler.cc
  link/robot_motion.cc
  link/robot_registry.cc
  link/site_mapping.cc)
target_include_directories(canary_server_link PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_link
  PUBLIC canary_common canary_mapping canary_robot_link_protocol canary_storage
         canary_server_core canary_server_net canary_server_workers
  PRIVATE canary_warnings)

canary_add_test(NAME server_link_test
  SOURCES link/hello_check_test.cc link/link_registry_test.cc
          link/link_sequence_test.cc link/robot_clock_test.cc
          link/hello_handler_test.cc link/robot_registry_test.cc
          link/robot_link_handler_test.cc link/robot_motion_test.cc
          link/site_mapping_test.cc link/link_service_test.cc
  LIBS canary_server_link canary_server_net_testing
       canary_server_core_testing)

# auth/: accounts, passwords, sessions and roles (libsodium, the account store).
add_library(canary_server_auth
  auth/auth_service.cc
  auth/login_throttle.cc
  auth/password.cc
  auth/roles.cc)
target_include_directories(canary_server_auth PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_auth
  PUBLIC canary_common canary_storage
  PRIVATE PkgConfig::sodium canary_warnings)

# api/: the route table, query parsing, JSON views, the alarm exports and
# the one place an exception becomes a 500 (answer.h); over net and auth.
add_library(canary_server_api
  api/accounts_api.cc
  api/alarm_export.cc
  api/alarms_api.cc
  api/alarm_query.cc
  api/answer.cc
  api/commands_api.cc
  api/api_gate.cc
  api/api_router.cc
  api/api_service.cc
  api/export_job.cc
  api/gas_maps_api.cc
  api/map_downloads.cc
  api/missions_api.cc
  api/planning_map_cache.cc
  api/query_params.cc
  api/robots_api.cc
  api/routes.cc
  api/sensors_api.cc
  api/site_3d_api.cc
  api/spool_file.cc)
target_include_directories(canary_server_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_api
  PUBLIC canary_common canary_mapping canary_robot_link_protocol canary_storage
         canary_server_auth canary_server_core canary_server_net
         canary_server_views canary_server_workers Boost::headers
         nlohmann_json::nlohmann_json
  PRIVATE canary_warnings)

# workers/: the background threads of SLAM, planning, the 3D picture and
# the visual map, on one WorkerThread (the thread, its lock, its stop). No
# Beast, no JSON: plain types in and out. OpenCV only decodes stereo
# frames' PNG and JPEG (workers/vision_worker.cc).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
add_library(canary_server_workers
  workers/worker_thread.cc
  workers/planning_worker.cc
  workers/site_3d.cc
  workers/slam_worker.cc
  workers/vision_worker.cc)
target_include_directories(canary_server_workers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_workers
  PUBLIC canary_common canary_mapping Threads::Threads
  PRIVATE opencv_core opencv_imgcodecs canary_warnings)

canary_add_test(NAME server_workers_test
  SOURCES workers/worker_thread_test.cc workers/planning_worker_test.cc
          workers/site_3d_test.cc workers/slam_worker_test.cc
          workers/vision_worker_test.cc
  LIBS canary_server_workers canary_mapping_testing)

# core/: the station's services in plain C++ types, no Beast, no JSON (the
# layer check keeps it so). Being filled (issue 25): the gas maps, each
# robot's pose track (where its readings were taken), the commands, the
# site frame's tie to WGS84, the stored alarms and the database's health so
# far; each on a Clock its tests move, on a real SQLite file.
add_library(canary_server_core
  core/alarm_book.cc
  core/command_tracker.cc
  core/core_services.cc
  core/gas_alarms.cc
  core/gas_maps.cc
  core/gas_pipeline.cc
  core/gas_sensors.cc
  core/mission.cc
  core/mission_control.cc
  core/pose_track.cc
  core/readings_recorder.cc
  core/sensor_records.cc
  core/site_frame_service.cc
  core/storage_health.cc)
target_include_directories(canary_server_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_server_core
  PUBLIC canary_common canary_mapping canary_robot_link_protocol
         canary_storage canary_server_workers
  PRIVATE canary_warnings)

# A real station database in a fresh directory, for the core and api tests.
add_library(canary_server_core_testing STATIC core/testing/temp_store.cc)
target_link_libraries(canary_server_core_testing
  PUBLIC canary_storage canary_server_core canary_mapping_testing GTest::gtest
  PRIVATE SQLite::SQLite3 canary_warnings)
canary_testing_library(canary_server_core_testing)

canary_add_test(NAME server_core_test
  SOURCES core/alarm_book_test.cc core/command_tracker_test.cc
          core/core_services_test.cc
          core/gas_alarms_test.cc core/gas_maps_test.cc
          core/gas_pipeline_test.cc
          core/gas_sensors_test.cc core/mission_control_test.cc
          core/mission_test.cc
          core/pose_track_test.cc
          core/readings_recorder_test.cc core/sensor_records_test.cc
          core/site_frame_service_test.cc
  LIBS canary_server_core canary_server_core_testing canary_mapping_testing)

# app/: the station itself, its workers and its configuration.
add_library(canary_server
  app/config.cc
  app/config_sections.cc
  app/health.cc
  app/io_thread.cc
  app/station.cc
  app/traffic_capture.cc
  app/websocket_endpoints.cc)
add_library(canary::server ALIAS canary_server)
target_include_directories(canary_server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(canary_server PUBLIC CANARY_VERSION="${CANARY_VERSION}")
target_link_libraries(canary_server
  PUBLIC canary_common canary_mapping canary_robot_link_protocol canary_storage
         canary_transport canary_server_net canary_server_auth canary_server_api
         canary_server_core canary_server_link canary_server_live
         canary_server_workers
         Boost::headers Boost::system Threads::Threads
         nlohmann_json::nlohmann_json
  PRIVATE canary_warnings)

add_executable(canary-station app/main.cc app/admin_commands.cc app/serve.cc)
target_compile_definitions(canary-station PRIVATE CANARY_DEFAULT_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
target_link_libraries(canary-station PRIVATE canary_server canary_warnings)

canary_add_test(NAME server_test
  SOURCES app/config_test.cc app/io_thread_test.cc
          api/spool_file_test.cc api/accounts_api_test.cc
          api/alarm_export_test.cc api/alarms_api_test.cc
          api/commands_api_test.cc api/gas_maps_api_test.cc
          api/map_downloads_test.cc api/missions_api_test.cc
          api/site_3d_api_test.cc api/api_router_test.cc
          api/planning_map_cache_test.cc
          api/robots_api_test.cc api/sensors_api_test.cc
          api/alarm_query_test.cc api/answer_test.cc api/api_gate_test.cc
          api/export_job_test.cc
          api/routes_test.cc auth/auth_service_test.cc
          auth/login_throttle_test.cc auth/password_test.cc
  LIBS canary_server canary_server_core_testing canary_mapping_testing)

# Helpers named as a neighbour's (CMakeLists.txt: CANARY_UNITY).
canary_no_unity(
  workers/vision_worker_test.cc)
