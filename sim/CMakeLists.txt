# Simulated world for canary-sim: scenario geometry, gas plumes and a
# simulated P3-AT robot. Pure and deterministic (no sockets, clocks, threads
# or files).
add_library(canary_sim_world
  geometry.cc
  gas_cell.cc
  gas_field.cc
  mission_recorder.cc
  robot_model.cc
  robot_warnings.cc
  scenario.cc
  stereo_renderer.cc
  uav_model.cc)
target_include_directories(canary_sim_world PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_sim_world
  PUBLIC canary_common canary_mapping
  PRIVATE canary_warnings)

canary_add_test(NAME sim_world_test
  SOURCES scenario_test.cc gas_cell_test.cc gas_field_test.cc mission_recorder_test.cc
          robot_model_test.cc
          robot_commands_test.cc robot_warnings_test.cc stereo_renderer_test.cc
          uav_model_test.cc
  LIBS canary_sim_world)

# canary-sim executable: see below
add_executable(canary-sim main.cc)
target_link_libraries(canary-sim PRIVATE canary_sim_world canary_robot_link_client
  nlohmann_json::nlohmann_json canary_warnings)
target_compile_definitions(canary-sim PRIVATE CANARY_SIM_VERSION="${CANARY_VERSION}")

add_executable(canary-replay replay_main.cc)
target_link_libraries(canary-replay PRIVATE canary_mapping canary_robot_link_client canary_warnings)

# Helpers named as a neighbour's (CMakeLists.txt: CANARY_UNITY).
canary_no_unity(
  robot_commands_test.cc
  uav_model_test.cc)
