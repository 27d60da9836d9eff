// A simulated Pioneer P3-AT class skid-steer (differential-drive) ground
// robot that drives a scenario's route and produces the data a real one
// would: drifting wheel odometry, a 180-degree laser scan, gas readings with
// sensor lag, a compass heading and, under open sky, GPS.
//
// Frames: the true pose, compass and GPS are in the site frame (x east,
// y north, metres; yaw counter-clockwise from +x, radians). The odometry pose
// is in the odometry frame (see RobotOptions::odometry_in_site_frame). Laser
// scans are in the robot frame (x forward, y left), the laser at the robot's
// centre, ROS LaserScan conventions; no return is +infinity and a return
// closer than range_min is -infinity (REP 117).
//
// Deterministic: all noise comes from std::mt19937_64 streams seeded from
// RobotOptions::seed, one stream per subsystem (motion/odometry, laser, each
// gas sensor, compass, GPS), so how often one sensor is read does not change
// another's noise or the trajectory. The same seed and the same sequence of
// calls give bit-identical results. No clocks, threads, files or sockets:
// time advances only through Step().
#ifndef CANARY_SIM_ROBOT_MODEL_H_
#define CANARY_SIM_ROBOT_MODEL_H_

#include <cstddef>
#include <cstdint>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common/time.h"
#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"
#include "sim/gas_field.h"
#include "sim/geometry.h"
#include "sim/scenario.h"

namespace canary::sim {

// A stream of noise: std::mt19937_64 with its own uniform and Gaussian
// transforms (the std:: distributions differ between standard libraries, so
// they would make the output platform-dependent).
class NoiseSource {
 public:
  explicit NoiseSource(std::uint64_t seed);

  // Uniform in [0, 1), 53 random bits.
  double Uniform();
  // Normal with mean 0 and standard deviation `sigma` (Box-Muller).
  double Gaussian(double sigma);

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// One gas sensor. Reading = first-order lag of the true concentration
// (time constant tau: 63 % of a step after tau, 95 % after 3 tau) + Gaussian
// noise, clamped to the measuring range, rounded to the resolution.
struct GasSensorSpec {
  std::string gas;         // "CH4", "H2S", "O2": the GasField name.
  std::string unit;        // "%vol", "ppm": the GasField unit.
  std::string technology;  // For logs: "NDIR", "electrochemical".
  double time_constant_s = 3.0;
  double noise_sigma = 0;  // In `unit`.
  double resolution = 0;   // In `unit`; 0 = no rounding.
  double min_value = 0;    // Measuring range, in `unit`.
  double max_value = 100;
};

// CH4, NDIR (infrared, pumped): tau 3 s, sigma 0.02 %vol, 0.01 %vol steps,
// range 0..5 %vol.
GasSensorSpec Ch4NdirSensor();
// H2S, electrochemical: tau 5 s (slowest, the diffusion barrier), sigma
// 0.3 ppm, 0.1 ppm steps, range 0..100 ppm.
GasSensorSpec H2sElectrochemicalSensor();
// O2, electrochemical: tau 4 s, sigma 0.03 %vol, 0.1 %vol steps, range
// 0..25 %vol.
GasSensorSpec O2ElectrochemicalSensor();
// CH4, H2S and O2 as above.
std::vector<GasSensorSpec> DefaultGasSensors();

class GasSensor {
 public:
  GasSensor(GasSensorSpec spec, std::uint64_t seed);

  // Sets the lag state as after a long exposure to `concentration`.
  void Settle(double concentration);
  // Advances the lag by dt_s seconds towards `concentration` (exact for a
  // concentration constant over the interval).
  void Update(double concentration, double dt_s);
  // The lagged concentration, without noise or rounding.
  double response() const { return response_; }
  // One reading: response + noise, clamped and rounded. Draws noise.
  double Read();

  const GasSensorSpec& spec() const { return spec_; }

 private:
  GasSensorSpec spec_;
  NoiseSource noise_;
  double response_ = 0;
};

struct GasReading {
  std::string gas;
  std::string unit;
  double value = 0;
};

// A GPS position fix in the site frame (convert with geo::LocalFrame).
struct GpsFix {
  double x_m = 0;
  double y_m = 0;
  double sigma_m = 0;  // Standard deviation per axis of the error, metres.
};

struct DriveOptions {
  double max_speed_mps = 0.5;
  double max_turn_rate_radps = 0.8;
  double max_accel_mps2 = 0.5;
  double max_angular_accel_radps2 = 2.0;
  // Turn rate command = gain * heading error, rad/s per rad.
  double heading_gain_per_s = 2.0;
  // At or above this heading error the robot stops and turns in place;
  // below it the speed tapers smoothly from full (no error) to 0.
  double turn_in_place_rad = 0.6;
  // A waypoint counts as reached within this distance.
  double waypoint_tolerance_m = 0.3;
  // The robot refuses a move that brings its centre closer than this to a
  // wall or into an obstacle (a bumper stop; counted in collision_steps()).
  double collision_radius_m = 0.3;
};

// Odometry error, after Thrun, Burgard & Fox, Probabilistic Robotics,
// sample_motion_model_odometry: the true motion between two odometry samples
// is split into rot1, trans, rot2 and each gets zero-mean Gaussian noise of
// variance alpha1 rot^2 + alpha2 trans^2 (rotations) and
// alpha3 trans^2 + alpha4 (rot1^2 + rot2^2) (translation); on top, the
// systematic errors of a real platform make the drift accumulate: a wheel
// scale error (odometry reads trans (1 + wheel_scale_error)) and a yaw bias
// per metre driven (unequal wheel diameters, tyre wear).
struct OdometryNoise {
  double alpha1 = 0.002;   // rad^2 per rad^2 of rotation.
  double alpha2 = 0.0001;  // rad^2 per m^2 of translation.
  double alpha3 = 0.0004;  // m^2 per m^2 of translation.
  double alpha4 = 0.0001;  // m^2 per rad^2 of rotation.
  double wheel_scale_error = 0.01;
  double yaw_bias_rad_per_m = 0.0005;
  // Odometry is sampled (and the noise applied) at this period, like the
  // P3-AT's 10 Hz server information packets, so the statistics do not
  // depend on the Step size. The pose is held between samples.
  double period_s = 0.1;
};

// A SICK LMS200-like 2-D laser at the robot's centre.
struct LaserOptions {
  int beam_count = 181;
  double angle_min_rad = -std::numbers::pi / 2;
  double angle_max_rad = std::numbers::pi / 2;  // 1 degree steps.
  double range_min_m = 0.1;
  double range_max_m = 30.0;
  // Range noise sigma = noise_sigma_m + noise_sigma_per_m * range.
  double noise_sigma_m = 0.01;
  double noise_sigma_per_m = 0.005;
  // Probability that a beam that hits a wall gives no return anyway.
  double dropout_probability = 0.002;
  // Extra dropout probability at grazing incidence (beyond 85 degrees from
  // the wall normal).
  double grazing_dropout_probability = 0.3;
  // Written to LaserScan::scan_time_s; the caller decides the real rate.
  double scan_period_s = 0.2;
};

struct RobotOptions {
  std::uint64_t seed = 1;
  // Stamp of simulated time 0 (Now() = start_time + elapsed_s()).
  Time start_time{};
  DriveOptions drive;
  OdometryNoise odometry;
  // true: odometry is reported in the site frame and starts at the true
  // start pose (the robot is set down on a surveyed spot). false: the ROS
  // convention, odometry starts at (0, 0, 0) (the odometry frame is the
  // start pose).
  bool odometry_in_site_frame = true;
  LaserOptions laser;
  // Sensors for gases the scenario does not know are left out.
  std::vector<GasSensorSpec> gas_sensors = DefaultGasSensors();
  double compass_noise_sigma_rad = 0.035;  // 2 degrees.
  double compass_bias_rad = 0;
  // GPS error: per axis a first-order Gauss-Markov process (slowly wandering,
  // like multipath and atmosphere errors) with this standard deviation and
  // correlation time.
  double gps_noise_sigma_m = 2.0;
  double gps_correlation_time_s = 20.0;
};

class SimulatedRobot {
 public:
  // Starts at scenario.start_pose at rest, with the gas sensors settled to
  // the concentrations there.
  explicit SimulatedRobot(Scenario scenario, RobotOptions options = {});

  // Advances the simulation by dt_s seconds: the waypoint controller (on
  // the true pose), accelerations, exact arc integration of the unicycle
  // kinematics, the bumper check, odometry, gas sensor lag and GPS error.
  // Steps longer than 50 ms are split into equal sub-steps. dt_s <= 0 does
  // nothing. Use a fixed step (e.g. 0.05 s) for reproducible runs.
  void Step(double dt_s);

  // --- State ---
  const mapping::Pose2D& true_pose() const { return true_pose_; }
  const mapping::Pose2D& odometry_pose() const { return odometry_pose_; }
  // The true velocities (forward, counter-clockwise).
  double linear_velocity_mps() const { return v_mps_; }
  double angular_velocity_radps() const { return w_radps_; }
  // Velocities over the last odometry sample, as odometry measures them.
  double odometry_linear_velocity_mps() const { return odom_v_mps_; }
  double odometry_angular_velocity_radps() const { return odom_w_radps_; }
  double elapsed_s() const { return elapsed_s_; }
  Time Now() const;
  double distance_travelled_m() const { return distance_m_; }
  // True once the last waypoint has been reached; the robot then stops.
  bool route_done() const { return route_done_; }
  // Index into scenario().route of the waypoint being driven to.
  std::size_t next_waypoint() const { return next_waypoint_; }
  // Sub-steps in which the bumper stopped a move (0 on a good route).
  int collision_steps() const { return collision_steps_; }

  // --- Sensors (each call draws fresh noise from its own stream) ---
  // A scan from the current true pose, stamped Now(); robot frame.
  mapping::LaserScan ScanLaser();
  // One reading per gas sensor, in RobotOptions::gas_sensors order.
  std::vector<GasReading> ReadGasSensors();
  // Heading in the site frame (true yaw + bias + noise), in [-pi, pi].
  double ReadCompassYaw();
  // A fix if the true position is under open sky, else nullopt.
  std::optional<GpsFix> ReadGps() const;

  const Scenario& scenario() const { return scenario_; }
  const GasField& gas_field() const { return gas_field_; }
  const std::vector<Segment>& wall_segments() const { return segments_; }
  const std::vector<GasSensor>& gas_sensors() const { return gas_sensors_; }

 private:
  void StepOnce(double h_s);
  void ComputeCommand(double* v_cmd_mps, double* w_cmd_radps);
  bool Blocked(Point2 p) const;
  void SampleOdometry();

  Scenario scenario_;
  RobotOptions options_;
  GasField gas_field_;
  std::vector<Segment> segments_;
  std::vector<GasSensor> gas_sensors_;

  NoiseSource motion_noise_;
  NoiseSource laser_noise_;
  NoiseSource compass_noise_;
  NoiseSource gps_noise_;

  mapping::Pose2D true_pose_;
  mapping::Pose2D odometry_pose_;
  mapping::Pose2D true_at_last_odometry_;
  double since_odometry_s_ = 0;
  double odom_v_mps_ = 0;
  double odom_w_radps_ = 0;
  double v_mps_ = 0;
  double w_radps_ = 0;
  double elapsed_s_ = 0;
  double distance_m_ = 0;
  std::size_t next_waypoint_ = 0;
  bool route_done_ = false;
  int collision_steps_ = 0;
  double gps_error_x_m_ = 0;
  double gps_error_y_m_ = 0;
};

}  // namespace canary::sim

#endif  // CANARY_SIM_ROBOT_MODEL_H_
