add_library(canary_mapping
  clustering/ellipse_fit.cc
  clustering/object_map.cc
  clustering/point_clustering.cc
  evaluation/feature_repeatability.cc
  evaluation/relation_metric.cc
  features/camera_calibration.cc
  features/feature_map.cc
  features/feature_matching.cc
  features/integral_image.cc
  features/known_rigs.cc
  features/rigid_ransac.cc
  features/stereo.cc
  features/surf.cc
  gas/alarm_engine.cc
  gas/gas_alarm_rules.cc
  gas/gas_reading_file.cc
  gas/kernel_dmv.cc
  gas/kernel_dmv_3d.cc
  gas/csv_table.cc
  gas/reference_comparison.cc
  gas/sensor_calibration.cc
  gas/sensor_health.cc
  grid/map_export.cc
  grid/occupancy_grid.cc
  occupancy3d/octree_map.cc
  planning/ellipse_planner.cc
  planning/frontiers.cc
  planning/grid_planner.cc
  planning/path_planner.cc
  pose/odometry_compass_fusion.cc
  pose/odometry_corrections.cc
  pose/site_frame_fit.cc
  pose/trajectory_pose.cc
  scan_matching/correlative_matcher_2d.cc
  scan_matching/icp_2d.cc
  scan_matching/kd_tree_2d.cc
  scan_matching/point_2d.cc
  sensor/carmen_log.cc
  slam/likelihood_field.cc
  slam/loop_closer.cc
  slam/motion_model.cc
  slam/pose_graph_2d.cc
  slam/rbpf_slam.cc)
add_library(canary::mapping ALIAS canary_mapping)
target_include_directories(canary_mapping PUBLIC ${PROJECT_SOURCE_DIR})
find_package(octomap 1.9 REQUIRED)
target_link_libraries(canary_mapping PUBLIC canary_common Eigen3::Eigen PRIVATE canary_warnings)
# OctoMap only in occupancy3d/octree_map.cc (its headers stay out of ours).
target_include_directories(canary_mapping SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(canary_mapping PRIVATE ${OCTOMAP_LIBRARIES})
# The rest of a Release build is -O2 (top CMakeLists.txt).
target_compile_options(canary_mapping PRIVATE $<$<CONFIG:Release>:-O3>)

# Synthetic worlds and scans for tests (here and in server/).
add_library(canary_mapping_testing STATIC testing/synthetic_world.cc)
target_link_libraries(canary_mapping_testing PUBLIC canary_mapping PRIVATE canary_warnings)
canary_testing_library(canary_mapping_testing)

# OpenCV for the tools, and for the tests that compare with it (the
# library itself does without).
find_package(OpenCV 4 REQUIRED COMPONENTS core features2d imgcodecs imgproc)

# OpenCV's SIFT, ORB and AKAZE behind the same interface as Canary's SURF,
# for the tools and benchmarks that compare them.
add_library(canary_features_opencv STATIC features/opencv_extractors.cc)
target_link_libraries(canary_features_opencv
  PUBLIC canary_mapping PRIVATE opencv_core opencv_features2d canary_warnings)

canary_add_test(NAME mapping_test
  SOURCES clustering/ellipse_fit_test.cc
          evaluation/feature_repeatability_test.cc
          features/euroc_localization_test.cc
          features/feature_map_test.cc features/feature_matching_test.cc
          features/rigid_ransac_test.cc features/stereo_test.cc
          features/surf_test.cc clustering/object_map_test.cc
          clustering/point_clustering_test.cc
          evaluation/relation_metric_test.cc gas/alarm_engine_test.cc
          gas/gas_alarm_rules_test.cc
          gas/gas_reading_file_test.cc gas/kernel_dmv_test.cc
          gas/kernel_dmv_3d_test.cc gas/sensor_calibration_test.cc
          gas/csv_table_test.cc gas/reference_comparison_test.cc gas/sensor_health_test.cc
          grid/map_export_test.cc grid/occupancy_grid_test.cc
          occupancy3d/octree_map_test.cc
          planning/ellipse_planner_test.cc planning/frontiers_test.cc
          planning/grid_planner_test.cc planning/path_planner_test.cc
          pose/odometry_compass_fusion_test.cc pose/odometry_corrections_test.cc
          pose/site_frame_fit_test.cc pose/trajectory_pose_test.cc
          scan_matching/correlative_matcher_2d_test.cc
          scan_matching/icp_2d_test.cc
          sensor/carmen_log_test.cc slam/motion_model_test.cc
          slam/likelihood_field_test.cc slam/loop_closer_test.cc
          slam/pose_graph_2d_test.cc slam/rbpf_slam_test.cc
  LIBS canary_mapping canary_mapping_testing opencv_core opencv_imgcodecs
       opencv_imgproc)

# canary-slam: the SLAM run offline on a CARMEN log. A tool (files, JSON,
# images), so it is not part of the library.
add_executable(canary-slam tools/slam_main.cc)
target_link_libraries(canary-slam PRIVATE
  canary_mapping opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json
  canary_warnings)

# canary-gasmap: a Kernel DM+V gas map from a file of readings, with its
# held-out NLPD and suspected sources.
add_executable(canary-gasmap tools/gasmap_main.cc)
target_link_libraries(canary-gasmap PRIVATE
  canary_mapping opencv_core opencv_imgcodecs opencv_imgproc
  nlohmann_json::nlohmann_json canary_warnings)

# canary-features: detect (keypoints and descriptors as JSON), evaluate (the
# Oxford protocol) and time, for every detector.
add_executable(canary-features tools/features_main.cc)
target_link_libraries(canary-features PRIVATE
  canary_features_opencv opencv_core opencv_imgcodecs opencv_imgproc
  nlohmann_json::nlohmann_json canary_warnings)

# Helpers named as a neighbour's (CMakeLists.txt: CANARY_UNITY).
canary_no_unity(
  scan_matching/correlative_matcher_2d.cc
  gas/kernel_dmv_3d_test.cc
  scan_matching/correlative_matcher_2d_test.cc
  slam/pose_graph_2d_test.cc
  slam/rbpf_slam_test.cc
  grid/map_export.cc
  evaluation/relation_metric.cc
  slam/likelihood_field_test.cc)
