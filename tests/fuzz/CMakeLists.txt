# Fuzz targets, built with clang's libFuzzer apart from the main (GCC) build:
#   scripts/fuzz [SECONDS]
# seed_tool checks that the seed corpora decode as their names say (and
# writes the encoder-built seeds: seed_tool write corpus).
cmake_minimum_required(VERSION 3.25)
project(canary_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(OpenSSL 3 REQUIRED)
find_package(Threads REQUIRED)

set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined)
# Line tables only (-g1): reports keep file:line, and the build (Beast in
# http_request_fuzz) takes markedly less time than with full debug info.
set(fuzz_flags -g1 -O1 -fsanitize=fuzzer ${sanitizers})
# The robot-link codec, compiled once for the two decoder targets and the
# seed tool (instrumented for coverage; the seed tool links without
# libFuzzer, whose coverage hooks the sanitizer runtime then provides).
add_library(fuzz_codec OBJECT ${root}/robot-link/protocol/codec.cc
  ${root}/common/time.cc)
target_include_directories(fuzz_codec PRIVATE ${root})
target_link_libraries(fuzz_codec PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(fuzz_codec PRIVATE -g1 -O1 -fsanitize=fuzzer-no-link
  ${sanitizers})

add_executable(robot_link_decode_fuzz robot_link_decode_fuzz.cc
  $<TARGET_OBJECTS:fuzz_codec>)
add_executable(station_frame_fuzz station_frame_fuzz.cc
  $<TARGET_OBJECTS:fuzz_codec>)
add_executable(carmen_line_fuzz carmen_line_fuzz.cc
  ${root}/mapping/sensor/carmen_log.cc ${root}/common/time.cc)
# Beast's request parser with the station's limits, and the static-file path
# of HttpSession (the file compiles server/net/http_session.cc into itself).
add_executable(http_request_fuzz http_request_fuzz.cc
  ${root}/common/logging.cc ${root}/common/time.cc)
target_link_libraries(http_request_fuzz PRIVATE
  Boost::headers OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
add_executable(seed_tool seed_tool.cc $<TARGET_OBJECTS:fuzz_codec>)
foreach(t robot_link_decode_fuzz station_frame_fuzz carmen_line_fuzz
          http_request_fuzz seed_tool)
  target_include_directories(${t} PRIVATE ${root})
  target_link_libraries(${t} PRIVATE nlohmann_json::nlohmann_json)
  if(t STREQUAL seed_tool)
    set(flags -g1 -O1 ${sanitizers})
  else()
    set(flags ${fuzz_flags})
  endif()
  target_compile_options(${t} PRIVATE ${flags})
  target_link_options(${t} PRIVATE ${flags})
endforeach()
