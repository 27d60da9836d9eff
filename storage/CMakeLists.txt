add_library(canary_storage
  account_store.cc
  sensor_store.cc
  sqlite/database.cc
  station_store.cc)
add_library(canary::storage ALIAS canary_storage)
target_include_directories(canary_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_storage
  PUBLIC canary_common canary_mapping
  PRIVATE SQLite::SQLite3 nlohmann_json::nlohmann_json canary_warnings)

canary_add_test(NAME storage_test
  SOURCES account_store_test.cc sensor_store_test.cc station_store_test.cc
          sqlite/database_test.cc
  LIBS canary_storage SQLite::SQLite3)

# canary-calibrate: fit, store and apply gas sensor calibrations, record
# bump tests, compare with a reference instrument (a tool: files, JSON).
add_executable(canary-calibrate tools/calibrate_main.cc)
target_link_libraries(canary-calibrate PRIVATE
  canary_storage nlohmann_json::nlohmann_json canary_warnings)
