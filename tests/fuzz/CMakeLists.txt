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
set(codec ${root}/robot-link/protocol/codec.cc ${root}/common/time.cc)

add_executable(robot_link_decode_fuzz robot_link_decode_fuzz.cc ${codec})
add_executable(station_frame_fuzz station_frame_fuzz.cc ${codec})
add_executable(carmen_line_fuzz carmen_line_fuzz.cc
  ${root}/mapping/sensor/carmen_log.cc ${root}/common/time.cc)
# Beast's request parser with the station's limits, and the static-file path
# of HttpSession (the file compiles server/net/http_session.cc into itself).
add_executable(http_request_fuzz http_request_fuzz.cc
  ${root}/common/logging.cc ${root}/common/time.cc)
target_link_libraries(http_request_fuzz PRIVATE
  Boost::headers OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
add_executable(seed_tool seed_tool.cc ${codec})
foreach(t robot_link_decode_fuzz station_frame_fuzz carmen_line_fuzz
          http_request_fuzz seed_tool)
  target_include_directories(${t} PRIVATE ${root})
  target_link_libraries(${t} PRIVATE nlohmann_json::nlohmann_json)
  if(t STREQUAL seed_tool)
    set(flags -g -O1 ${sanitizers})
  else()
    set(flags -g -O1 -fsanitize=fuzzer ${sanitizers})
  endif()
  target_compile_options(${t} PRIVATE ${flags})
  target_link_options(${t} PRIVATE ${flags})
endforeach()
