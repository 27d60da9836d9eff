# Benchmarks: timing goals live here, never in tests. Not run by scripts/test.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(canary-pipeline-bench pipeline_bench.cc)
  target_link_libraries(canary-pipeline-bench PRIVATE
    canary_mapping canary_robot_link_protocol canary_server benchmark::benchmark
    canary_warnings)
else()
  message(STATUS "Google Benchmark not found: benchmarks are not built")
endif()

# The ellipse-waypoint planner against grid A* on a map (bench/plan.sh).
add_executable(canary-plan-bench plan_bench.cc)
target_link_libraries(canary-plan-bench PRIVATE canary_mapping canary_warnings)

# N robots and M dashboards against one station (bench/load.sh).
add_executable(canary-load load.cc)
target_link_libraries(canary-load PRIVATE
  canary_robot_link_client Boost::headers Boost::system Threads::Threads
  nlohmann_json::nlohmann_json canary_warnings)

# Scan registration on real logs, with PCL's ICP as the reference
# (bench/icp_eval.cc is the only file that includes PCL).
find_package(PCL 1.13 QUIET COMPONENTS common kdtree registration)
if(PCL_FOUND)
  add_executable(canary-icp-eval icp_eval.cc)
  target_include_directories(canary-icp-eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(canary-icp-eval PRIVATE ${PCL_DEFINITIONS})
  # GCC 12 reports Eigen's SSE loads inside PCL's SVD estimator as out of
  # bounds once inlined (a known false positive); it is not our code.
  target_compile_options(canary-icp-eval PRIVATE -Wno-array-bounds)
  target_link_libraries(canary-icp-eval PRIVATE
    canary_mapping pcl_common pcl_registration pcl_kdtree pcl_search canary_warnings)
else()
  message(STATUS "PCL not found: canary-icp-eval is not built")
endif()

# The alarm history's filters on a million rows (docs/BENCHMARKS.md).
add_executable(canary-alarm-history-bench alarm_history_bench.cc)
target_link_libraries(canary-alarm-history-bench PRIVATE
  canary_storage canary_common SQLite::SQLite3 canary_warnings)
