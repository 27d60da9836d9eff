# libFuzzer targets, built in the sanitizer tree (clang, CANARY_FUZZ=ON:
# scripts/build-sanitized) beside the tests. Run with scripts/fuzz [SECONDS].
# The station files each target feeds are compiled once more here with
# libFuzzer's coverage instrumentation (-fsanitize=fuzzer-no-link): on every
# file of the tree it made the build 40 % longer for coverage no target
# reaches. seed_tool checks that the seed corpora decode as their names say
# (and writes the encoder-built seeds: seed_tool write corpus); it links
# without libFuzzer, whose coverage hooks the sanitizer runtime then provides.
set(fuzz_dir ${PROJECT_BINARY_DIR}/fuzz)
function(canary_add_fuzz_objects name)
  add_library(${name} OBJECT ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json
    Boost::headers Eigen3::Eigen canary_warnings)
  # -O1: the rest of the tree is -O0, at which the targets ran 9x slower.
  target_compile_options(${name} PRIVATE -O1 -fsanitize=fuzzer-no-link)
endfunction()
canary_add_fuzz_objects(fuzz_codec ${PROJECT_SOURCE_DIR}/robot-link/protocol/codec.cc)
canary_add_fuzz_objects(fuzz_carmen ${PROJECT_SOURCE_DIR}/mapping/sensor/carmen_log.cc)
canary_add_fuzz_objects(fuzz_http ${PROJECT_SOURCE_DIR}/server/net/http_message.cc)

function(canary_add_fuzz_target name source objects)
  add_executable(${name} ${source} $<TARGET_OBJECTS:${objects}>)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${fuzz_dir})
  target_link_libraries(${name} PRIVATE canary_common nlohmann_json::nlohmann_json
    Boost::headers Eigen3::Eigen canary_warnings)
  if(NOT name STREQUAL seed_tool)
    target_compile_options(${name} PRIVATE -O1 -fsanitize=fuzzer-no-link)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()
canary_add_fuzz_target(robot_link_decode_fuzz robot_link_decode_fuzz.cc fuzz_codec)
canary_add_fuzz_target(station_frame_fuzz station_frame_fuzz.cc fuzz_codec)
canary_add_fuzz_target(carmen_line_fuzz carmen_line_fuzz.cc fuzz_carmen)
# Beast's request parser with the station's limits and its static-file rules.
canary_add_fuzz_target(http_request_fuzz http_request_fuzz.cc fuzz_http)
canary_add_fuzz_target(seed_tool seed_tool.cc fuzz_codec)
add_custom_target(canary_fuzz_targets DEPENDS robot_link_decode_fuzz
  station_frame_fuzz carmen_line_fuzz http_request_fuzz seed_tool)
