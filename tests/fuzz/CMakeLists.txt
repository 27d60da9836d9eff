# Fuzz targets, built with clang's libFuzzer apart from the main (GCC) build:
#   scripts/fuzz [SECONDS]
cmake_minimum_required(VERSION 3.25)
project(canary_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(nlohmann_json 3 REQUIRED)

set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(flags -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)

add_executable(robot_link_decode_fuzz robot_link_decode_fuzz.cc
  ${root}/robot-link/protocol/codec.cc ${root}/common/time.cc)
add_executable(carmen_line_fuzz carmen_line_fuzz.cc
  ${root}/mapping/sensor/carmen_log.cc ${root}/common/time.cc)
foreach(t robot_link_decode_fuzz carmen_line_fuzz)
  target_include_directories(${t} PRIVATE ${root})
  target_compile_options(${t} PRIVATE ${flags})
  target_link_options(${t} PRIVATE ${flags})
  target_link_libraries(${t} PRIVATE nlohmann_json::nlohmann_json)
endforeach()
