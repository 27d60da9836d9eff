add_library(canary_mapping
  gas/gas_alarm_rules.cc
  grid/occupancy_grid.cc
  pose/odometry_compass_fusion.cc
  scan_matching/icp_2d.cc
  scan_matching/kd_tree_2d.cc
  scan_matching/point_2d.cc
  sensor/carmen_log.cc)
add_library(canary::mapping ALIAS canary_mapping)
target_include_directories(canary_mapping PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canary_mapping PUBLIC canary_common Eigen3::Eigen PRIVATE canary_warnings)

canary_add_test(NAME mapping_test
  SOURCES gas/gas_alarm_rules_test.cc grid/occupancy_grid_test.cc
          pose/odometry_compass_fusion_test.cc scan_matching/icp_2d_test.cc
          sensor/carmen_log_test.cc
  LIBS canary_mapping)
