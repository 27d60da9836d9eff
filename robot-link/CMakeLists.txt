# Wire format: pure, no networking (the station and robots share it).
add_library(canary_robot_link_protocol
  protocol/clock_offset.cc
  protocol/codec.cc)
add_library(canary::robot_link_protocol ALIAS canary_robot_link_protocol)
target_include_directories(canary_robot_link_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_robot_link_protocol
  PUBLIC canary_common canary_mapping
  PRIVATE nlohmann_json::nlohmann_json canary_warnings)

# A connection's bytes, plain TCP or TLS, as one Beast stream type (the
# station's sessions and the robot-side client).
add_library(canary_transport transport/byte_stream.cc)
add_library(canary::transport ALIAS canary_transport)
target_include_directories(canary_transport PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_transport
  PUBLIC Boost::headers Boost::system OpenSSL::SSL Threads::Threads
  PRIVATE canary_warnings)

# Robot-side client (Beast WebSocket, TLS through OpenSSL), used by canary-sim.
add_library(canary_robot_link_client
  client/outbox_store.cc
  client/robot_link_client.cc)
add_library(canary::robot_link_client ALIAS canary_robot_link_client)
target_include_directories(canary_robot_link_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_robot_link_client
  PUBLIC canary_robot_link_protocol
  PRIVATE canary_transport canary_warnings)

canary_add_test(NAME robot_link_test
  SOURCES protocol/clock_offset_test.cc protocol/codec_test.cc
          client/robot_link_client_test.cc
          client/outbox_store_test.cc
  LIBS canary_robot_link_protocol canary_robot_link_client nlohmann_json::nlohmann_json)
