// A simulated Pioneer P3-AT class skid-steer (differential-drive) ground
// robot that drives a scenario's route and produces the data a real one
// would: drifting wheel odometry, a 180-degree laser scan, gas readings with
// sensor lag, a compass heading and, under open sky, GPS; plus a battery, a
// radio link quality and a mission layer that executes the station's motion
// commands (docs/robot-link.md 7.1).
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
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/command_state.h"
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
  // Commanded targets, path points and the straight legs between them must
  // keep this far from every wall: the collision radius plus room for the
  // corners the waypoint controller cuts. (The leg from where the robot
  // stands may come as close as the robot already is.)
  double path_clearance_m = 0.5;
  // A commanded yaw (go_to_pose, return_home) counts as reached within this.
  double yaw_tolerance_rad = 0.05;
  // A command fails once the bumper has kept the robot within
  // blocked_progress_m of one spot for longer than this, simulated time.
  double blocked_timeout_s = 5.0;
  double blocked_progress_m = 0.2;
  // follow_path is tracked by pure pursuit (Coulter 1992): steer on the
  // arc to the point this far ahead along the path, lookahead_min_m plus
  // lookahead_s x speed, so the robot slows and looks short at corners
  // and cuts them by centimetres, not by the lookahead.
  double lookahead_min_m = 0.3;
  double lookahead_s = 0.9;
  // A running command_state with progress_pct every this many percent.
  double progress_step_pct = 10;
};

// A P3-AT with three 12 V 7.2 Ah sealed lead-acid batteries in parallel
// (259 Wh). Pioneer quotes about 3 h of driving on them: at 0.5 m/s the
// robot draws idle + 0.5 * 100 = 86 W, 259 Wh / 86 W = 3.0 h; standing
// still with the laser and computer on it lasts 259 / 36 = 7.2 h. Skid
// steering scrubs the tyres when turning, so turns cost energy too.
struct BatteryOptions {
  double start_pct = 100;
  double capacity_wh = 259.2;
  // Computer, SICK laser (about 20 W), sensors, motor controller.
  double idle_power_w = 36;
  // Motors, per metre driven (50 W at 0.5 m/s).
  double drive_energy_j_per_m = 100;
  // Motors, per radian turned (24 W turning in place at 0.8 rad/s).
  double turn_energy_j_per_rad = 30;
  // Resting pack voltage, linear in the charge: a rough lead-acid curve.
  double full_voltage_v = 12.8;
  double empty_voltage_v = 11.6;
};

// Radio link quality, the robot's view of it (status link_quality_pct): the
// station stands outside, so it is 100 % under open sky (the yard); inside
// the workings it falls linearly with the straight-line distance from
// Scenario::radio_portal and by a fixed amount per wall segment the line to
// the portal crosses (a pillar in the way is two faces, 2 x 10 %: radio
// does not go through coal, it goes around corners at a loss). Clamped to
// 0..100. In the mine: 97.5 % at (2.5, 15.5) just inside the portal,
// 71.5 % at (28.5, 15.5) down the middle entry, 64 % at (9, 2.5) behind one
// pillar, 0 % at the east end behind three.
struct LinkOptions {
  double loss_pct_per_m = 1.0;
  double loss_pct_per_wall = 10.0;
};

// The link quality at `p`, in percent; see LinkOptions. `walls` are the
// scenario's WallSegments().
double LinkQualityPct(const Scenario& scenario, std::span<const Segment> walls,
                      Point2 p, const LinkOptions& options = {});

// What the robot's motion is doing.
enum class MotionState {
  kIdle,            // Nothing to do: at rest, or done.
  kFollowingRoute,  // Driving Scenario::route (at start, or explore).
  kGoingToPose,     // go_to_pose.
  kFollowingPath,   // follow_path.
  kReturningHome,   // return_home.
  kStopped,         // stop: braking, then holding position.
};
// "idle", "following_route", "going_to_pose", "following_path",
// "returning_home", "stopped".
std::string_view MotionStateName(MotionState state);

// The states of docs/robot-link.md 5.12 (a robot sends the first six of
// common/command_state.h).
using canary::CommandState;

// The immediate answer to a command.
struct CommandResult {
  bool accepted = false;
  std::string message;  // Why it was rejected; empty when accepted.
};

// A command's state change, to send as command_state.
struct CommandEvent {
  std::string command_id;
  CommandState state = CommandState::kAccepted;
  std::string message;  // Why it was rejected, failed or cancelled.
  // follow_path's share of its length driven, 0..100, on running events.
  std::optional<double> progress_pct;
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
  BatteryOptions battery;
  LinkOptions link;
  // true: the robot drives scenario.route once from t = 0, as if told to
  // explore (without a command id); false: it waits for commands.
  bool drive_route_at_start = true;
};

// Commands (docs/robot-link.md 7.1). Each motion command (GoToPose,
// FollowPath, ReturnHome, Explore, Stop) is answered at once with accepted
// or rejected; an accepted one cancels the running one (which reports
// cancelled), reports running, and later done or failed. A rejected command
// changes nothing. All of these state changes, with the command's id, queue
// up for TakeCommandEvents(), in order, so the caller can send each as a
// command_state. A command id seen before (among the last 1024) is a
// resend: the command is not executed again, its latest state is queued
// again and returned. Commands never throw; non-finite numbers are rejected.
//
// Paths are straight legs between points; without a planner every leg must
// be free (DriveOptions::path_clearance_m from every wall), checked when the
// command arrives. A command fails when the bumper has blocked the robot
// for DriveOptions::blocked_timeout_s, or when the battery is flat.
class SimulatedRobot {
 public:
  // Starts at scenario.start_pose at rest, with the gas sensors settled to
  // the concentrations there.
  explicit SimulatedRobot(Scenario scenario, RobotOptions options = {});

  // --- Commands ---
  // Drives straight to `target` (site frame) and then, if given, turns in
  // place to `yaw_rad`. Done within DriveOptions::waypoint_tolerance_m (and
  // yaw_tolerance_rad). Rejected if the target is outside scenario.bounds,
  // inside an obstacle, too close to a wall, or not in line of sight.
  CommandResult GoToPose(std::string command_id, Point2 target,
                         std::optional<double> yaw_rad = std::nullopt);
  // Drives through 1 to 1000 points in order by pure pursuit (see
  // DriveOptions); done within waypoint_tolerance_m of the last one.
  // Reports progress (running, with progress_pct) every progress_step_pct.
  // Rejected if any point or leg (the first from the robot's position) is
  // not free, as for GoToPose; leading points within waypoint_tolerance_m
  // of the robot count as reached and are skipped.
  // With odometry_frame the points are in the robot's odometry frame and
  // the robot tracks them with its odometry pose (as a robot without a map
  // of its own does; its odometry drift then shows), after the checks
  // above on where they lie now.
  CommandResult FollowPath(std::string command_id, std::vector<Point2> path,
                           bool odometry_frame = false);
  // Halts now (as fast as the deceleration limits allow) and holds
  // position until the next motion command; done once at rest. Accepted
  // whenever the command id is not empty.
  CommandResult Stop(std::string command_id);
  // Drives back to scenario.start_pose along its own breadcrumb trail
  // (true positions every 0.5 m, reversed, with the legs that have line of
  // sight short-cut), then turns to the start yaw. Accepted unless the
  // battery is flat.
  CommandResult ReturnHome(std::string command_id);
  // Drives scenario.route from the waypoint it was heading for when the
  // route was interrupted, if that is in line of sight, else from the
  // nearest route waypoint in line of sight (the first of equally near
  // ones, so after the route is done it starts over). Done at the route's
  // end. Exploration bounds (7.1) are not modelled: the route is the only
  // exploration the simulator knows.
  CommandResult Explore(std::string command_id);
  // The command state changes since the last call, oldest first.
  std::vector<CommandEvent> TakeCommandEvents();
  // The latest state of a command seen recently, or nullopt.
  std::optional<CommandState> CommandStateOf(std::string_view command_id) const;
  // Id of the motion command that is running (accepted, not yet done,
  // failed or cancelled); empty if none (also for the route driven at
  // start).
  const std::string& current_command_id() const { return current_command_; }
  MotionState motion_state() const { return motion_state_; }
  // The status message's mode: "idle", "autonomous" (route, go to pose,
  // follow path), "returning" or "stopped".
  std::string_view StatusMode() const;
  // The points the current go_to_pose, follow_path or return_home drives
  // through (empty otherwise).
  const std::vector<Point2>& active_path() const { return path_; }
  // The breadcrumb trail return_home retraces: the start position, then
  // true positions at least 0.5 m apart, each dropped again when the next
  // one is in line of sight of its predecessor.
  const std::vector<Point2>& breadcrumbs() const { return breadcrumbs_; }

  // Advances the simulation by dt_s seconds: the mission and waypoint
  // controller (on the true pose; queues command events), accelerations, exact
  // arc integration of the unicycle kinematics, the bumper check, odometry, gas
  // sensor lag and GPS error. Steps longer than 50 ms are split into equal
  // sub-steps. dt_s <= 0 does nothing. Use a fixed step (e.g. 0.05 s) for
  // reproducible runs.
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
  // True once the last route waypoint has been reached (the robot then
  // stops) and until explore drives the route again.
  bool route_done() const { return route_done_; }
  // Index into scenario().route of the waypoint being driven to.
  std::size_t next_waypoint() const { return next_waypoint_; }
  // Sub-steps in which the bumper stopped a move (0 on a good route).
  int collision_steps() const { return collision_steps_; }
  // State of charge, 0..100; see BatteryOptions. At 0 the robot halts.
  double battery_pct() const;
  // Resting pack voltage for battery_pct().
  double battery_voltage_v() const;
  // LinkQualityPct at the true position.
  double link_quality_pct() const;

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
  // Steers along path[*index...]; false (and a zero command) once the last
  // point is reached.
  bool DriveAlong(const std::vector<Point2>& path, std::size_t* index,
                  double* v_cmd_mps, double* w_cmd_radps);
  // Pure pursuit along path_origin_, path_ (path_index_ is the leg being
  // driven); false once at the end.
  bool PursuePath(double* v_cmd_mps, double* w_cmd_radps);
  bool Blocked(Point2 p) const;
  void SampleOdometry();
  void RecordBreadcrumb();
  void WatchForBlockage(bool bumped, double h_s);

  Point2 Here() const { return {true_pose_.x_m, true_pose_.y_m}; }
  // Empty if `p` may be driven to, else why not; `what` names it.
  std::string CheckTarget(Point2 p, const std::string& what) const;
  // True if the straight leg a-b keeps `clearance_m` from every wall.
  bool LegFree(Point2 a, Point2 b, double clearance_m) const;
  // The clearance a leg starting at the robot's position must keep.
  double FirstLegClearance() const;
  // Resend handling: true (and *result set) if `id` was seen before.
  bool IsResend(const std::string& id, CommandResult* result);
  CommandResult Reject(const std::string& id, std::string reason);
  // Cancels the running command and starts `id` in `state`.
  CommandResult Start(const std::string& id, MotionState state);
  // Ends the running command (if any) in `state`.
  void Finish(CommandState state, std::string message = {});
  void Emit(const std::string& id, CommandState state, std::string message);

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
  // The route has been driven (from t = 0 or by explore) and, unless
  // route_done_, was interrupted at next_waypoint_.
  bool route_started_ = false;
  int collision_steps_ = 0;
  double gps_error_x_m_ = 0;
  double gps_error_y_m_ = 0;

  // Mission.
  MotionState motion_state_ = MotionState::kIdle;
  std::string current_command_;
  std::vector<Point2> path_;
  std::size_t path_index_ = 0;
  // follow_path: where the robot stood when it began (the first leg's
  // start), the whole length, and the last progress reported.
  Point2 path_origin_{};
  bool path_in_odometry_ = false;
  double path_length_m_ = 0;
  double reported_progress_pct_ = 0;
  std::optional<double> goal_yaw_rad_;
  std::vector<Point2> breadcrumbs_;
  std::optional<Point2> blocked_at_;
  double blocked_for_s_ = 0;
  std::vector<CommandEvent> events_;
  // Latest event per recently seen command id; ids in arrival order.
  std::vector<std::pair<std::string, CommandEvent>> seen_;

  double battery_used_j_ = 0;
};

}  // namespace canary::sim

#endif  // CANARY_SIM_ROBOT_MODEL_H_
