# Benchmarks: timing goals live here, never in tests. Not run by scripts/test.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(canary-pipeline-bench pipeline_bench.cc)
  target_link_libraries(canary-pipeline-bench PRIVATE
    canary_mapping canary_robot_link_protocol benchmark::benchmark canary_warnings)
else()
  message(STATUS "Google Benchmark not found: benchmarks are not built")
endif()

# Robot -> station -> dashboard latency over the real link (bench/link_latency.sh).
add_executable(canary-link-bench link_latency.cc)
target_link_libraries(canary-link-bench PRIVATE
  canary_robot_link_client Boost::headers Boost::system Threads::Threads
  nlohmann_json::nlohmann_json canary_warnings)
