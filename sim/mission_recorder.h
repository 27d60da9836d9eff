// Records a simulated mission as a CARMEN log with exact ground truth, so
// SLAM accuracy can be measured against the truth instead of against another
// SLAM's output. The robot drives its scenario's route; the log holds what a
// real robot's logger would (raw odometry, noisy scans), and beside it go
// the true trajectory and relations in the format of Kümmerle et al. 2009
// ("On measuring the accuracy of SLAM algorithms"): local pairs along the
// path, and loop-closure pairs where the robot comes back to a place after a
// long drive. Streams only: no files, clocks or threads.
#ifndef CANARY_SIM_MISSION_RECORDER_H_
#define CANARY_SIM_MISSION_RECORDER_H_

#include <cstddef>
#include <functional>
#include <ostream>

#include "sim/robot_model.h"

namespace canary::sim {

struct RecordOptions {
  double step_s = 0.05;         // Simulation step.
  double laser_period_s = 0.2;  // 5 Hz, as the Radish logs' SICKs.
  double odometry_period_s = 0.1;
  double gas_period_s = 0.5;  // As a live robot reports (canary-sim).
  // The recording stops when the route is done or at this simulated time.
  double max_duration_s = 3600;
  // Local relations: each pose with the first one this far on along the
  // path (or turned this much), chained.
  double local_spacing_m = 1.0;
  double local_spacing_rad = 0.5;
  // Loop-closure relations: a pose and an earlier one at least
  // loop_min_path_m of driving before it, within loop_max_distance_m and
  // loop_max_yaw_rad of it (so both scans see the same walls); at most one
  // pair per loop_spacing_m of path.
  double loop_min_path_m = 40;
  double loop_max_distance_m = 2.0;
  double loop_max_yaw_rad = 0.8;
  double loop_spacing_m = 2.0;
};

struct RecordStats {
  std::size_t scans = 0;
  std::size_t local_relations = 0;
  std::size_t loop_relations = 0;
  double duration_s = 0;  // Simulated.
  double distance_m = 0;  // True path length.
  int collision_steps = 0;
  bool route_done = false;
};

// Called about once per simulated second with the simulated time so far.
using RecordProgressFn = std::function<void(double elapsed_s)>;
// Called with each gas sensor's reading, the robot's true pose when it was
// taken and the simulated time, every gas_period_s.
using RecordGasFn = std::function<void(
    const GasReading& reading, const mapping::Pose2D& true_pose, double t_s)>;

// Drives 'robot' along its route from where it stands and writes:
//  - 'log': a CARMEN log, FLASER (181 beams over 180 degrees, no return as
//    81.91 m) and ODOM lines, with the robot's odometry in the pose fields
//    and simulated seconds as both timestamps;
//  - 'truth': "t x y theta" of the true pose per scan (site frame);
//  - 'local_relations', 'loop_relations': "t1 t2 x y 0 0 0 yaw" between
//    true poses, the second pose in the frame of the first (metres, rad);
//  - to 'gas', when given, every gas sensor's readings.
// Deterministic for the robot's seed. Cost: the simulation plus
// O(scans^2) for the loop search (a few million pose pairs at most).
RecordStats RecordMission(SimulatedRobot* robot, const RecordOptions& options,
                          std::ostream* log, std::ostream* truth,
                          std::ostream* local_relations,
                          std::ostream* loop_relations,
                          const RecordProgressFn& progress = {},
                          const RecordGasFn& gas = {});

}  // namespace canary::sim

#endif  // CANARY_SIM_MISSION_RECORDER_H_
