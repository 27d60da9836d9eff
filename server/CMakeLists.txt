add_library(canary_server
  api/alarm_export.cc
  api/alarm_query.cc
  api/json_views.cc
  api/query_params.cc
  api/routes.cc
  app/config.cc
  app/gas_maps.cc
  app/planning_worker.cc
  app/gas_sensors.cc
  app/site_3d.cc
  app/spool_file.cc
  app/station_3d.cc
  app/vision_worker.cc
  app/slam_worker.cc
  app/station.cc
  app/station_missions.cc
  app/station_sensors.cc
  app/traffic_capture.cc
  auth/auth_service.cc
  auth/password.cc
  auth/roles.cc
  net/http_message.cc
  net/http_session.cc
  net/connection_limit.cc
  net/listener.cc
  net/tls.cc
  net/websocket_session.cc)
add_library(canary::server ALIAS canary_server)
target_include_directories(canary_server PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(canary_server PUBLIC CANARY_VERSION="${CANARY_VERSION}")
target_link_libraries(canary_server
  PUBLIC canary_common canary_mapping canary_robot_link_protocol canary_storage
         canary_transport
         Boost::headers Boost::system OpenSSL::SSL Threads::Threads
         nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::sodium opencv_core opencv_imgcodecs canary_warnings)
# OpenCV only decodes stereo frames' PNG and JPEG (app/vision_worker.cc).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)

add_executable(canary-station app/main.cc)
target_compile_definitions(canary-station PRIVATE CANARY_DEFAULT_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
target_link_libraries(canary-station PRIVATE canary_server canary_warnings)

canary_add_test(NAME server_test
  SOURCES app/config_test.cc app/gas_maps_test.cc app/planning_worker_test.cc
          app/gas_sensors_test.cc app/site_3d_test.cc app/vision_worker_test.cc
          app/slam_worker_test.cc app/spool_file_test.cc
          api/alarm_export_test.cc
          api/alarm_query_test.cc
          api/json_views_test.cc
          api/routes_test.cc auth/auth_service_test.cc
  LIBS canary_server canary_mapping_testing)
