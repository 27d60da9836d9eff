#include "sim/mission_recorder.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace canary::sim {
namespace {

using mapping::Compose;
using mapping::Inverse;
using mapping::NormalizeAngle;
using mapping::Pose2D;

// CARMEN's "no return" for a SICK LMS (the Radish logs write 81.91 or 81.83).
constexpr double kNoReturnM = 81.91;

struct TruePose {
  double t_s;
  Pose2D pose;
  double path_m;  // Driven so far.
};

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

void WriteRelation(std::ostream* out, const TruePose& a, const TruePose& b) {
  const Pose2D d = Compose(Inverse(a.pose), b.pose);
  *out << Fixed(a.t_s, 6) << " " << Fixed(b.t_s, 6) << " " << Fixed(d.x_m, 6)
       << " " << Fixed(d.y_m, 6) << " 0 0 0 " << Fixed(d.yaw_rad, 6) << "\n";
}

}  // namespace

RecordStats RecordMission(SimulatedRobot* robot, const RecordOptions& options,
                          std::ostream* log, std::ostream* truth,
                          std::ostream* local_relations,
                          std::ostream* loop_relations,
                          const RecordProgressFn& progress,
                          const RecordGasFn& gas) {
  RecordStats stats;
  *log << "# CARMEN log recorded by canary-sim --record: scenario "
       << robot->scenario().name
       << ". Pose fields hold the robot's raw odometry; the true trajectory "
          "and relations are in the files beside this one.\n"
       << "PARAM robot_frontlaser_max 30.0 canary-sim 0.000000\n";
  std::vector<TruePose> poses;
  const double start_s = robot->elapsed_s();
  double next_laser_s = start_s, next_odom_s = start_s, next_progress_s = 0;
  double next_gas_s = start_s;
  double travelled_m = 0;
  Pose2D previous = robot->true_pose();
  // The robot samples its odometry every 0.1 s at the end of a step; scans
  // are taken on those same steps, so each FLASER line's odometry is of the
  // scan's own moment (as CARMEN's logger interpolates it), not up to a
  // period stale. The tolerance keeps float sums of step_s from slipping a
  // scan one step late.
  constexpr double kSlackS = 1e-6;
  while (!robot->route_done() &&
         robot->elapsed_s() - start_s < options.max_duration_s) {
    const double t = robot->elapsed_s();
    if (t >= next_odom_s - kSlackS) {
      next_odom_s += options.odometry_period_s;
      const Pose2D& o = robot->odometry_pose();
      *log << "ODOM " << Fixed(o.x_m, 6) << " " << Fixed(o.y_m, 6) << " "
           << Fixed(o.yaw_rad, 6) << " "
           << Fixed(robot->odometry_linear_velocity_mps(), 6) << " "
           << Fixed(robot->odometry_angular_velocity_radps(), 6) << " 0 "
           << Fixed(t, 6) << " canary-sim " << Fixed(t, 6) << "\n";
    }
    if (t >= next_laser_s - kSlackS) {
      next_laser_s += options.laser_period_s;
      const mapping::LaserScan scan = robot->ScanLaser();
      const Pose2D& o = robot->odometry_pose();
      *log << "FLASER " << scan.ranges_m.size();
      for (float r : scan.ranges_m) {
        *log << " "
             << (std::isfinite(r) && r >= scan.range_min_m
                     ? Fixed(r, 3)
                     : Fixed(kNoReturnM, 2));
      }
      const std::string odometry =
          Fixed(o.x_m, 6) + " " + Fixed(o.y_m, 6) + " " + Fixed(o.yaw_rad, 6);
      *log << " " << odometry << " " << odometry << " " << Fixed(t, 6)
           << " canary-sim " << Fixed(t, 6) << "\n";
      const Pose2D& p = robot->true_pose();
      *truth << Fixed(t, 6) << " " << Fixed(p.x_m, 6) << " " << Fixed(p.y_m, 6)
             << " " << Fixed(p.yaw_rad, 6) << "\n";
      poses.push_back({t, p, travelled_m});
      stats.scans++;
    }
    if (gas && t >= next_gas_s - kSlackS) {
      next_gas_s += options.gas_period_s;
      for (const GasReading& g : robot->ReadGasSensors()) {
        gas(g, robot->true_pose(), t);
      }
    }
    if (progress && t >= next_progress_s) {
      next_progress_s = t + 1;
      progress(t - start_s);
    }
    robot->Step(options.step_s);
    const Pose2D& now = robot->true_pose();
    travelled_m += std::hypot(now.x_m - previous.x_m, now.y_m - previous.y_m);
    previous = now;
  }

  // Local pairs: a chain of poses about local_spacing_m apart.
  std::size_t from = 0;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const TruePose& a = poses[from];
    const TruePose& b = poses[i];
    if (b.path_m - a.path_m >= options.local_spacing_m ||
        std::abs(NormalizeAngle(b.pose.yaw_rad - a.pose.yaw_rad)) >=
            options.local_spacing_rad) {
      WriteRelation(local_relations, a, b);
      stats.local_relations++;
      from = i;
    }
  }
  // Loop pairs: back at a place seen long before; the nearest earlier pose.
  double last_loop_m = -1e18;
  for (std::size_t j = 0; j < poses.size(); ++j) {
    const TruePose& b = poses[j];
    if (b.path_m - last_loop_m < options.loop_spacing_m) continue;
    std::size_t best = poses.size();
    double best_d = options.loop_max_distance_m;
    for (std::size_t i = 0; i < j; ++i) {
      const TruePose& a = poses[i];
      if (b.path_m - a.path_m < options.loop_min_path_m) break;
      const double d =
          std::hypot(b.pose.x_m - a.pose.x_m, b.pose.y_m - a.pose.y_m);
      if (d <= best_d &&
          std::abs(NormalizeAngle(b.pose.yaw_rad - a.pose.yaw_rad)) <=
              options.loop_max_yaw_rad) {
        best = i;
        best_d = d;
      }
    }
    if (best == poses.size()) continue;
    WriteRelation(loop_relations, poses[best], b);
    stats.loop_relations++;
    last_loop_m = b.path_m;
  }
  stats.duration_s = robot->elapsed_s() - start_s;
  stats.distance_m = travelled_m;
  stats.collision_steps = robot->collision_steps();
  stats.route_done = robot->route_done();
  return stats;
}

}  // namespace canary::sim
