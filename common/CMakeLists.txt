add_library(canary_common
  command_state.cc
  geo/local_frame.cc
  geo/mgrs.cc
  logging.cc
  security/token.cc
  time.cc)
add_library(canary::common ALIAS canary_common)
target_include_directories(canary_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_common
  PRIVATE canary_geographiclib OpenSSL::Crypto canary_warnings)

canary_add_test(NAME common_test
  SOURCES command_state_test.cc geo/local_frame_test.cc geo/mgrs_test.cc security/token_test.cc
          time_test.cc
  LIBS canary_common)
