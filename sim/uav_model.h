// A simulated micro UAV (a quadrotor of the size the second paper flies):
// it takes off beside the ground robot, flies the scenario's route at a
// cruise altitude, and produces what its sensors would: a drifting
// visual-inertial odometry pose with height, a forward depth camera's point
// cloud (pitched down, ray-cast against the walls extruded to
// Scenario::wall_height_m, the floor and the roof), gas readings at its
// height, a 3D compass (heading, and level attitude) and GPS under open
// sky. It obeys go_to_pose (straight, so in the workings the station's
// planned follow_path is the safe way), follow_path, stop and return_home;
// explore is rejected with a reason.
//
// Gas at height: the scenario's plumes are a field at the ground robot's
// sensor height (0.5 m); the UAV reads it scaled by a vertical profile:
// methane, lighter than air, layers under the roof (up to 2.5 times at
// the roof), hydrogen sulphide, heavier, thins with height (e-folding
// 2 m), the rest is well mixed.
//
// Frames: site frame (x east, y north, z up from the floor), metres, yaw
// counter-clockwise from +x. The depth cloud is in the base frame (x
// forward, y left, z up). Deterministic: noise from seeded streams; no
// clocks, threads, files or sockets.
#ifndef CANARY_SIM_UAV_MODEL_H_
#define CANARY_SIM_UAV_MODEL_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/time.h"
#include "sim/gas_field.h"
#include "sim/geometry.h"
#include "sim/robot_model.h"
#include "sim/scenario.h"

namespace canary::sim {

struct Pose3 {
  double x_m = 0, y_m = 0, z_m = 0, yaw_rad = 0;
};

struct DepthCameraOptions {
  int columns = 48;
  int rows = 36;
  double horizontal_fov_rad = 1.02;  // 58 degrees, a Kinect's.
  double vertical_fov_rad = 0.79;    // 45 degrees.
  double pitch_rad = -0.35;          // 20 degrees down.
  double min_range_m = 0.4;
  double max_range_m = 8.0;
  double noise_sigma_m = 0.01;  // Plus noise_per_m2 * range^2.
  double noise_per_m2 = 0.0015;
};

struct UavOptions {
  std::uint64_t seed = 1;
  Time start_time{};
  double cruise_speed_mps = 1.0;
  double climb_rate_mps = 0.5;
  double cruise_altitude_m = 1.8;  // Above the floor; under the roof.
  double max_yaw_rate_radps = 1.2;
  double waypoint_tolerance_m = 0.3;
  // Take-off point: the scenario's start plus this offset.
  double start_offset_x_m = 0;
  double start_offset_y_m = -2.0;
  bool fly_route_at_start = true;
  // Odometry: a random walk in position and heading per metre flown.
  double odometry_drift_m_per_sqrt_m = 0.01;
  double odometry_yaw_drift_rad_per_sqrt_m = 0.002;
  double compass_noise_sigma_rad = 0.03;
  double gps_noise_sigma_m = 1.5;
  double endurance_s = 1500;  // Full battery to empty, flying.
  DepthCameraOptions depth;
  std::vector<GasSensorSpec> gas_sensors = DefaultGasSensors();
};

// The vertical profile above (1 at 0.5 m).
double GasHeightFactor(std::string_view gas, double z_m, double roof_m);

class SimulatedUav {
 public:
  SimulatedUav(Scenario scenario, UavOptions options);

  // Advances simulated time by dt_s (at most 0.2 s per call is accurate).
  void Step(double dt_s);
  Time Now() const;
  double elapsed_s() const { return t_s_; }

  const Pose3& true_pose() const { return true_pose_; }
  // The UAV's own estimate: site frame at take-off, drifting.
  const Pose3& odometry_pose() const { return odometry_pose_; }
  double speed_mps() const { return speed_mps_; }
  double yaw_rate_radps() const { return yaw_rate_radps_; }
  double distance_flown_m() const { return flown_m_; }

  // Base-frame points of one depth image (invalid pixels left out).
  std::vector<std::array<float, 3>> ReadDepthCloud();
  std::vector<GasReading> ReadGasSensors();
  double ReadCompassYaw();
  // Under open sky only: site x, y, z with noise.
  struct GpsFix3 {
    double x_m = 0, y_m = 0, z_m = 0, sigma_m = 0;
  };
  std::optional<GpsFix3> ReadGps();
  double battery_pct() const;
  // "autonomous", "returning", "stopped" or "idle".
  std::string_view StatusMode() const;
  const std::vector<GasSensor>& gas_sensors() const { return gas_sensors_; }

  // Motion commands; states go to TakeCommandEvents().
  void GoToPose(const std::string& id, double x_m, double y_m);
  // Flies the points in order at cruise altitude (its own frame: the
  // UAV's odometry frame is the site frame at take-off, so both agree).
  void FollowPath(const std::string& id,
                  const std::vector<std::array<double, 2>>& path_m);
  void Stop(const std::string& id);
  void ReturnHome(const std::string& id);
  void Reject(const std::string& id, const std::string& why);
  std::vector<CommandEvent> TakeCommandEvents();

 private:
  enum class Mode { kRoute, kGoTo, kReturn, kHold, kLanded };
  void SetTargets(std::vector<std::array<double, 3>> targets, Mode mode,
                  const std::string& command_id);
  void FinishCommand(CommandState state, const std::string& message);

  Scenario scenario_;
  UavOptions options_;
  std::vector<Segment> walls_;
  GasField gas_field_;
  std::vector<GasSensor> gas_sensors_;
  NoiseSource motion_noise_, depth_noise_, compass_noise_, gps_noise_;
  double t_s_ = 0;
  Pose3 true_pose_, odometry_pose_, home_;
  double speed_mps_ = 0, yaw_rate_radps_ = 0;
  double flown_m_ = 0, flying_s_ = 0;
  Mode mode_ = Mode::kLanded;
  std::vector<std::array<double, 3>> targets_;
  size_t next_target_ = 0;
  std::string command_id_;
  std::vector<CommandEvent> events_;
};

}  // namespace canary::sim

#endif  // CANARY_SIM_UAV_MODEL_H_
