# Benchmarks: timing goals live here, never in tests. Not run by scripts/test.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(canary-pipeline-bench pipeline_bench.cc)
  target_link_libraries(canary-pipeline-bench PRIVATE
    canary_mapping canary_robot_link_protocol benchmark::benchmark canary_warnings)
else()
  message(STATUS "Google Benchmark not found: benchmarks are not built")
endif()

# N robots and M dashboards against one station (bench/load.sh).
add_executable(canary-load load.cc)
target_link_libraries(canary-load PRIVATE
  canary_robot_link_client Boost::headers Boost::system Threads::Threads
  nlohmann_json::nlohmann_json canary_warnings)
