cmake_minimum_required(VERSION 3.25)
# C too: PCL's VTK dependency looks for MPI's C interface (bench/ only).
project(canary VERSION 0.3.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -O2 as Debian builds packages: -O3 added a fifth to the compile time of the
# Beast-heavy files for nothing measurable; mapping/ keeps -O3 (its
# benchmarks were measured so).
string(REPLACE "-O3" "-O2" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(CANARY_WERROR "Treat warnings as errors (CI)" OFF)
option(CANARY_BUILD_BENCH "Build the benchmarks in bench/" ON)
# Unity builds: a target's sources compiled eight to a file, so Eigen, Beast,
# nlohmann and GoogleTest are parsed once per eight files instead of once per
# file. scripts/test and scripts/build-sanitized turn them on (a clean build
# on two cores, docs/BENCHMARKS.md: the sanitizer tree 4.4 min instead of 6.2,
# the Release tree 7.6 instead of about 8); off by default, so a change to one
# file rebuilds that file only. Files whose file-local helpers share a name
# with a neighbour's are left out (canary_no_unity in their folder).
option(CANARY_UNITY "Unity builds (eight sources per compilation)" OFF)
if(CANARY_UNITY)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE 8)
endif()
# Sources compiled on their own in a unity build: each defines, in its
# anonymous namespace, a helper named as one of its neighbours' does.
function(canary_no_unity)
  set_source_files_properties(${ARGN} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endfunction()

# lld: the Release tree's links took a fifth of GNU ld's time, the
# sanitizer tree's (instrumented, with debug info) about a third
# (docs/BENCHMARKS.md); scripts/setup installs it. GNU ld if it is missing.
option(CANARY_LLD "Link with lld when the compiler can" ON)
if(CANARY_LLD)
  include(CheckLinkerFlag)
  check_linker_flag(CXX -fuse-ld=lld CANARY_HAVE_LLD)
  if(CANARY_HAVE_LLD)
    add_link_options(-fuse-ld=lld)
  endif()
endif()

include(CTest)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake /usr/share/cmake/geographiclib)
include(CanaryWarnings)
include(CanarySanitize)
include(CanaryTesting)

find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL 3 REQUIRED)
# Argon2id password hashes (Debian's OpenSSL 3.0 has no Argon2).
find_package(PkgConfig REQUIRED)
pkg_check_modules(sodium REQUIRED IMPORTED_TARGET libsodium>=1.0.18)
find_package(GeographicLib REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)

# GeographicLib's find module has no imported target.
add_library(canary_geographiclib INTERFACE)
target_include_directories(canary_geographiclib SYSTEM INTERFACE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(canary_geographiclib INTERFACE ${GeographicLib_LIBRARIES})

# Compiled in so --version and /api/health agree with the build.
set(CANARY_VERSION ${PROJECT_VERSION})

add_subdirectory(common)
add_subdirectory(mapping)
add_subdirectory(robot-link)
add_subdirectory(storage)
add_subdirectory(server)
add_subdirectory(sim)
add_subdirectory(tests)
if(CANARY_BUILD_BENCH)
  add_subdirectory(bench)
endif()
canary_tune_sanitizer_tree()
