#include "sim/robot_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <sstream>
#include <utility>

namespace canary::sim {
namespace {

using mapping::NormalizeAngle;

constexpr double kMaxSubstepS = 0.05;
// Beyond this angle from the wall normal a beam is grazing.
const double kCosGrazing = std::cos(85.0 * std::numbers::pi / 180.0);

// SplitMix64 (Steele, Lea & Flood 2014): independent seeds per stream.
std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  return SplitMix64(SplitMix64(seed) ^ (stream * 0xd1b54a32d192ed03ULL));
}

enum Stream : std::uint64_t {
  kMotionStream = 1,
  kLaserStream,
  kCompassStream,
  kGpsStream,
  kFirstGasStream,  // Gas sensor i uses kFirstGasStream + i.
};

// Speed factor for a heading error: 1 at 0, smoothly down to 0 at the
// turn-in-place threshold, 0 beyond.
double SpeedTaper(double heading_error_rad, double turn_in_place_rad) {
  const double e = std::abs(heading_error_rad);
  if (e >= turn_in_place_rad) return 0;
  const double c0 = std::cos(turn_in_place_rad);
  return (std::cos(e) - c0) / (1 - c0);
}

double MoveToward(double value, double target, double max_change) {
  return value + std::clamp(target - value, -max_change, max_change);
}

// Breadcrumbs for return_home: one per this much driving.
constexpr double kBreadcrumbSpacingM = 0.5;
// Return-home short cuts look this many breadcrumbs ahead at most, which
// bounds the work for a very long trail (the trail is thinned as it is
// recorded, so it rarely has this many points per loop).
constexpr std::size_t kShortcutLookahead = 256;
// follow_path takes at most this many points (docs/robot-link.md 7.1).
constexpr std::size_t kMaxPathPoints = 1000;
// Command ids remembered to recognise resends.
constexpr std::size_t kSeenCommands = 1024;
constexpr double kJoulesPerWh = 3600;

bool IsFinite(Point2 p) { return std::isfinite(p.x_m) && std::isfinite(p.y_m); }

std::string FormatPoint(Point2 p) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "(%.2f, %.2f)", p.x_m, p.y_m);
  return buffer;
}

std::string FormatMetres(double m) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2f m", m);
  return buffer;
}

bool HasArea(const Rect& r) {
  return r.max_x_m > r.min_x_m && r.max_y_m > r.min_y_m;
}

}  // namespace

double LinkQualityPct(const Scenario& scenario, std::span<const Segment> walls,
                      Point2 p, const LinkOptions& options) {
  if (UnderSky(scenario, p)) return 100;
  const Point2 portal = scenario.radio_portal.value_or(
      Point2{scenario.start_pose.x_m, scenario.start_pose.y_m});
  const int walls_crossed = CountIntersections(walls, Segment{p, portal});
  const double pct = 100 - options.loss_pct_per_m * Distance(p, portal) -
                     options.loss_pct_per_wall * walls_crossed;
  return std::clamp(pct, 0.0, 100.0);
}

std::string_view MotionStateName(MotionState state) {
  switch (state) {
    case MotionState::kIdle:
      return "idle";
    case MotionState::kFollowingRoute:
      return "following_route";
    case MotionState::kGoingToPose:
      return "going_to_pose";
    case MotionState::kFollowingPath:
      return "following_path";
    case MotionState::kReturningHome:
      return "returning_home";
    case MotionState::kStopped:
      return "stopped";
  }
  return "idle";
}

NoiseSource::NoiseSource(std::uint64_t seed) : engine_(seed) {}

double NoiseSource::Uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double NoiseSource::Gaussian(double sigma) {
  if (has_spare_) {
    has_spare_ = false;
    return sigma * spare_;
  }
  const double u1 = 1.0 - Uniform();  // (0, 1]: log is finite.
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return sigma * r * std::cos(a);
}

GasSensorSpec Ch4NdirSensor() {
  return GasSensorSpec{.gas = "CH4",
                       .unit = "%vol",
                       .technology = "NDIR",
                       .time_constant_s = 3.0,
                       .noise_sigma = 0.02,
                       .resolution = 0.01,
                       .min_value = 0,
                       .max_value = 5};
}

GasSensorSpec H2sElectrochemicalSensor() {
  return GasSensorSpec{.gas = "H2S",
                       .unit = "ppm",
                       .technology = "electrochemical",
                       .time_constant_s = 5.0,
                       .noise_sigma = 0.3,
                       .resolution = 0.1,
                       .min_value = 0,
                       .max_value = 100};
}

GasSensorSpec O2ElectrochemicalSensor() {
  return GasSensorSpec{.gas = "O2",
                       .unit = "%vol",
                       .technology = "electrochemical",
                       .time_constant_s = 4.0,
                       .noise_sigma = 0.03,
                       .resolution = 0.1,
                       .min_value = 0,
                       .max_value = 25};
}

std::vector<GasSensorSpec> DefaultGasSensors() {
  return {Ch4NdirSensor(), H2sElectrochemicalSensor(),
          O2ElectrochemicalSensor()};
}

GasSensor::GasSensor(GasSensorSpec spec, std::uint64_t seed)
    : spec_(std::move(spec)), noise_(seed) {}

void GasSensor::Settle(double concentration) { response_ = concentration; }

void GasSensor::Update(double concentration, double dt_s) {
  if (dt_s <= 0) return;
  if (spec_.time_constant_s <= 0) {
    response_ = concentration;
    return;
  }
  const double k = 1.0 - std::exp(-dt_s / spec_.time_constant_s);
  response_ += k * (concentration - response_);
}

double GasSensor::Read() {
  double value = response_ + noise_.Gaussian(spec_.noise_sigma);
  value = std::clamp(value, spec_.min_value, spec_.max_value);
  if (spec_.resolution > 0) {
    // Divide by the step count where it is whole (0.1, 0.01): 202 / 10 is
    // the double nearest 20.2, 202 * 0.1 is not, and readings print as such.
    const double steps = std::round(1.0 / spec_.resolution);
    if (steps >= 1 && std::abs(steps * spec_.resolution - 1.0) < 1e-9) {
      value = std::round(value * steps) / steps;
    } else {
      value = std::round(value / spec_.resolution) * spec_.resolution;
    }
  }
  return value;
}

SimulatedRobot::SimulatedRobot(Scenario scenario, RobotOptions options)
    : scenario_(std::move(scenario)),
      options_(std::move(options)),
      gas_field_(scenario_),
      segments_(WallSegments(scenario_)),
      motion_noise_(StreamSeed(options_.seed, kMotionStream)),
      laser_noise_(StreamSeed(options_.seed, kLaserStream)),
      compass_noise_(StreamSeed(options_.seed, kCompassStream)),
      gps_noise_(StreamSeed(options_.seed, kGpsStream)),
      true_pose_(scenario_.start_pose),
      true_at_last_odometry_(scenario_.start_pose) {
  if (options_.odometry_in_site_frame) odometry_pose_ = true_pose_;
  std::uint64_t stream = kFirstGasStream;
  for (const GasSensorSpec& spec : options_.gas_sensors) {
    const std::optional<double> c =
        gas_field_.Concentration(spec.gas, true_pose_.x_m, true_pose_.y_m, 0.0);
    if (!c.has_value()) continue;
    gas_sensors_.emplace_back(spec, StreamSeed(options_.seed, stream++));
    gas_sensors_.back().Settle(*c);
  }
  gps_error_x_m_ = gps_noise_.Gaussian(options_.gps_noise_sigma_m);
  gps_error_y_m_ = gps_noise_.Gaussian(options_.gps_noise_sigma_m);
  route_done_ = scenario_.route.empty();
  if (options_.drive_route_at_start && !route_done_) {
    motion_state_ = MotionState::kFollowingRoute;
    route_started_ = true;
  }
  breadcrumbs_.push_back(Here());
}

Time SimulatedRobot::Now() const {
  return options_.start_time +
         std::chrono::nanoseconds(std::llround(elapsed_s_ * 1e9));
}

void SimulatedRobot::Step(double dt_s) {
  if (!(dt_s > 0)) return;
  const int n = static_cast<int>(std::ceil(dt_s / kMaxSubstepS - 1e-9));
  const double h = dt_s / std::max(n, 1);
  for (int i = 0; i < std::max(n, 1); ++i) StepOnce(h);
}

void SimulatedRobot::ComputeCommand(double* v_cmd_mps, double* w_cmd_radps) {
  *v_cmd_mps = 0;
  *w_cmd_radps = 0;
  const DriveOptions& d = options_.drive;
  if (battery_pct() <= 0 && motion_state_ != MotionState::kIdle &&
      motion_state_ != MotionState::kStopped) {
    Finish(CommandState::kFailed, "battery flat");
    motion_state_ = MotionState::kIdle;
  }
  switch (motion_state_) {
    case MotionState::kIdle:
      return;
    case MotionState::kStopped:
      // The stop command is done once the robot is at rest.
      if (v_mps_ == 0 && w_radps_ == 0) Finish(CommandState::kDone);
      return;
    case MotionState::kFollowingRoute:
      if (!DriveAlong(scenario_.route, &next_waypoint_, v_cmd_mps,
                      w_cmd_radps)) {
        route_done_ = true;
        motion_state_ = MotionState::kIdle;
        Finish(CommandState::kDone);
      }
      return;
    case MotionState::kFollowingPath:
      if (PursuePath(v_cmd_mps, w_cmd_radps)) return;
      motion_state_ = MotionState::kIdle;
      path_.clear();
      Finish(CommandState::kDone);
      return;
    case MotionState::kGoingToPose:
    case MotionState::kReturningHome:
      if (DriveAlong(path_, &path_index_, v_cmd_mps, w_cmd_radps)) return;
      if (goal_yaw_rad_) {
        const double error =
            NormalizeAngle(*goal_yaw_rad_ - true_pose_.yaw_rad);
        if (std::abs(error) > d.yaw_tolerance_rad) {
          *w_cmd_radps =
              std::clamp(d.heading_gain_per_s * error, -d.max_turn_rate_radps,
                         d.max_turn_rate_radps);
          return;
        }
      }
      motion_state_ = MotionState::kIdle;
      path_.clear();
      Finish(CommandState::kDone);
      return;
  }
}

bool SimulatedRobot::DriveAlong(const std::vector<Point2>& path,
                                std::size_t* index, double* v_cmd_mps,
                                double* w_cmd_radps) {
  *v_cmd_mps = 0;
  *w_cmd_radps = 0;
  const DriveOptions& d = options_.drive;
  std::size_t& next = *index;
  const Point2 here{true_pose_.x_m, true_pose_.y_m};
  while (next < path.size() &&
         Distance(here, path[next]) < d.waypoint_tolerance_m) {
    ++next;
  }
  if (next >= path.size()) return false;
  const Point2 target = path[next];
  const double dist = Distance(here, target);
  const double bearing =
      std::atan2(target.y_m - here.y_m, target.x_m - here.x_m);
  const double error = NormalizeAngle(bearing - true_pose_.yaw_rad);
  *w_cmd_radps = std::clamp(d.heading_gain_per_s * error,
                            -d.max_turn_rate_radps, d.max_turn_rate_radps);

  // Speed through the waypoint: full if the path goes straight on, 0 if it
  // turns by turn_in_place_rad or more, or if it is the last one.
  double corner_speed = 0;
  if (next + 1 < path.size()) {
    const Point2 after = path[next + 1];
    const double turn = NormalizeAngle(
        std::atan2(after.y_m - target.y_m, after.x_m - target.x_m) - bearing);
    corner_speed = d.max_speed_mps * SpeedTaper(turn, d.turn_in_place_rad);
  }
  // Brake so as to reach corner_speed at half the tolerance radius.
  const double brake = 0.8 * d.max_accel_mps2;
  const double approach =
      std::sqrt(corner_speed * corner_speed +
                2 * brake * std::max(0.0, dist - 0.5 * d.waypoint_tolerance_m));
  *v_cmd_mps = std::min(d.max_speed_mps, approach) *
               SpeedTaper(error, d.turn_in_place_rad);
  return true;
}

bool SimulatedRobot::PursuePath(double* v_cmd_mps, double* w_cmd_radps) {
  *v_cmd_mps = 0;
  *w_cmd_radps = 0;
  const DriveOptions& d = options_.drive;
  if (path_.empty()) return false;
  // The pose the path is tracked with: the true one (a robot localised in
  // the site frame), or the odometry's.
  const mapping::Pose2D& pose = path_in_odometry_ ? odometry_pose_ : true_pose_;
  const Point2 here{pose.x_m, pose.y_m};
  auto leg_start = [&](std::size_t i) {
    return i == 0 ? path_origin_ : path_[i - 1];
  };
  // Project onto the current leg; move on while the next leg is nearer.
  auto project = [&](std::size_t i, double* t) {
    const Point2 a = leg_start(i), b = path_[i];
    const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
    const double l2 = dx * dx + dy * dy;
    *t = l2 > 0 ? std::clamp(
                      ((here.x_m - a.x_m) * dx + (here.y_m - a.y_m) * dy) / l2,
                      0.0, 1.0)
                : 1.0;
    return std::hypot(here.x_m - (a.x_m + *t * dx),
                      here.y_m - (a.y_m + *t * dy));
  };
  double t = 0;
  double dist = project(path_index_, &t);
  while (path_index_ + 1 < path_.size()) {
    double t2 = 0;
    const double d2 = project(path_index_ + 1, &t2);
    if (t < 1.0 && d2 >= dist) break;
    ++path_index_;
    t = t2;
    dist = d2;
  }
  // Distance along the path still to go, from the projection.
  const Point2 a = leg_start(path_index_), b = path_[path_index_];
  const Point2 foot{a.x_m + t * (b.x_m - a.x_m), a.y_m + t * (b.y_m - a.y_m)};
  double to_go = Distance(foot, b);
  for (std::size_t i = path_index_ + 1; i < path_.size(); ++i) {
    to_go += Distance(path_[i - 1], path_[i]);
  }
  const Point2 end = path_.back();
  // At the end (not merely passing near it earlier on the path).
  if (Distance(here, end) < d.waypoint_tolerance_m &&
      to_go < d.waypoint_tolerance_m + 0.5) {
    return false;
  }
  if (path_length_m_ > 0 && d.progress_step_pct > 0) {
    const double pct =
        std::clamp(100 * (1 - to_go / path_length_m_), 0.0, 100.0);
    if (pct >= reported_progress_pct_ + d.progress_step_pct &&
        !current_command_.empty()) {
      reported_progress_pct_ =
          std::floor(pct / d.progress_step_pct) * d.progress_step_pct;
      Emit(current_command_, CommandState::kRunning, "");
      events_.back().progress_pct = reported_progress_pct_;
    }
  }
  // The lookahead point: 'look' metres on from the foot along the path.
  const double look = d.lookahead_min_m + d.lookahead_s * std::abs(v_mps_);
  Point2 target = end;
  double left = look;  // Along the path from the foot.
  Point2 from = foot;
  for (std::size_t i = path_index_; i < path_.size(); ++i) {
    const double seg = Distance(from, path_[i]);
    if (seg >= left) {
      const double f = seg > 0 ? left / seg : 0;
      target = {from.x_m + f * (path_[i].x_m - from.x_m),
                from.y_m + f * (path_[i].y_m - from.y_m)};
      break;
    }
    left -= seg;
    from = path_[i];
  }
  const double bearing =
      std::atan2(target.y_m - here.y_m, target.x_m - here.x_m);
  const double alpha = NormalizeAngle(bearing - pose.yaw_rad);
  const double ld = std::max(Distance(here, target), 1e-3);
  if (std::abs(alpha) >= d.turn_in_place_rad) {
    *w_cmd_radps = std::clamp(d.heading_gain_per_s * alpha,
                              -d.max_turn_rate_radps, d.max_turn_rate_radps);
    return true;
  }
  // Slow for the next corner (a sharp one to a stop) and for the end.
  double corner_speed = d.max_speed_mps;
  double to_corner = Distance(here, b);
  if (path_index_ + 1 < path_.size()) {
    const Point2 c = path_[path_index_ + 1];
    const double turn =
        NormalizeAngle(std::atan2(c.y_m - b.y_m, c.x_m - b.x_m) -
                       std::atan2(b.y_m - a.y_m, b.x_m - a.x_m));
    corner_speed =
        std::max(0.1, d.max_speed_mps * SpeedTaper(turn, d.turn_in_place_rad));
  } else {
    corner_speed = 0;
    to_corner = to_go;
  }
  const double brake = 0.8 * d.max_accel_mps2;
  double v = std::min(d.max_speed_mps,
                      std::sqrt(corner_speed * corner_speed +
                                2 * brake * std::max(0.0, to_corner - 0.1)));
  v = std::max(v, 0.08) * SpeedTaper(alpha, d.turn_in_place_rad);
  const double curvature = 2 * std::sin(alpha) / ld;
  if (std::abs(curvature) * v > d.max_turn_rate_radps) {
    v = d.max_turn_rate_radps / std::abs(curvature);
  }
  *v_cmd_mps = v;
  *w_cmd_radps = v * curvature;
  return true;
}

bool SimulatedRobot::Blocked(Point2 p) const {
  return InsideObstacle(scenario_, p) || DistanceToNearestWall(segments_, p) <
                                             options_.drive.collision_radius_m;
}

void SimulatedRobot::StepOnce(double h_s) {
  const DriveOptions& d = options_.drive;
  double v_cmd = 0, w_cmd = 0;
  ComputeCommand(&v_cmd, &w_cmd);
  v_mps_ = MoveToward(v_mps_, v_cmd, d.max_accel_mps2 * h_s);
  w_radps_ = MoveToward(w_radps_, w_cmd, d.max_angular_accel_radps2 * h_s);

  // Exact integration of constant (v, w) over the sub-step: an arc.
  const double yaw0 = true_pose_.yaw_rad;
  const double dyaw = w_radps_ * h_s;
  double dx, dy;
  if (std::abs(dyaw) < 1e-9) {
    dx = v_mps_ * h_s * std::cos(yaw0 + 0.5 * dyaw);
    dy = v_mps_ * h_s * std::sin(yaw0 + 0.5 * dyaw);
  } else {
    const double r = v_mps_ / w_radps_;
    dx = r * (std::sin(yaw0 + dyaw) - std::sin(yaw0));
    dy = -r * (std::cos(yaw0 + dyaw) - std::cos(yaw0));
  }
  const Point2 next{true_pose_.x_m + dx, true_pose_.y_m + dy};
  const bool bumped = (dx != 0 || dy != 0) && Blocked(next);
  double moved_m = 0;
  if (bumped) {
    v_mps_ = 0;  // Bumper: the turn still happens, the move does not.
    ++collision_steps_;
  } else {
    true_pose_.x_m = next.x_m;
    true_pose_.y_m = next.y_m;
    moved_m = std::hypot(dx, dy);
    distance_m_ += moved_m;
  }
  true_pose_.yaw_rad = NormalizeAngle(yaw0 + dyaw);
  elapsed_s_ += h_s;

  const BatteryOptions& b = options_.battery;
  battery_used_j_ += b.idle_power_w * h_s + b.drive_energy_j_per_m * moved_m +
                     b.turn_energy_j_per_rad * std::abs(dyaw);
  RecordBreadcrumb();
  WatchForBlockage(bumped, h_s);

  since_odometry_s_ += h_s;
  if (since_odometry_s_ >= options_.odometry.period_s - 1e-9) {
    SampleOdometry();
  }

  for (GasSensor& sensor : gas_sensors_) {
    const std::optional<double> c = gas_field_.Concentration(
        sensor.spec().gas, true_pose_.x_m, true_pose_.y_m, elapsed_s_);
    sensor.Update(c.value_or(0.0), h_s);
  }

  const double tau = options_.gps_correlation_time_s;
  const double phi = tau > 0 ? std::exp(-h_s / tau) : 0.0;
  const double kick =
      options_.gps_noise_sigma_m * std::sqrt(std::max(0.0, 1 - phi * phi));
  gps_error_x_m_ = phi * gps_error_x_m_ + gps_noise_.Gaussian(kick);
  gps_error_y_m_ = phi * gps_error_y_m_ + gps_noise_.Gaussian(kick);
}

void SimulatedRobot::RecordBreadcrumb() {
  const Point2 here = Here();
  if (Distance(here, breadcrumbs_.back()) < kBreadcrumbSpacingM) return;
  // Online thinning: the last crumb is redundant if its predecessor sees
  // the new one. Every pair of neighbours is then either a free leg or
  // 0.5 m of the robot's own track, so the trail stays drivable.
  const std::size_t n = breadcrumbs_.size();
  if (n >= 2 &&
      LegFree(breadcrumbs_[n - 2], here, options_.drive.path_clearance_m)) {
    breadcrumbs_.back() = here;
  } else {
    breadcrumbs_.push_back(here);
  }
}

void SimulatedRobot::WatchForBlockage(bool bumped, double h_s) {
  const DriveOptions& d = options_.drive;
  if (current_command_.empty() || motion_state_ == MotionState::kStopped) {
    blocked_at_.reset();
    return;
  }
  if (bumped && !blocked_at_) {
    blocked_at_ = Here();
    blocked_for_s_ = 0;
  }
  if (!blocked_at_) return;
  if (Distance(Here(), *blocked_at_) > d.blocked_progress_m) {
    blocked_at_.reset();  // Got past it.
    return;
  }
  blocked_for_s_ += h_s;
  if (blocked_for_s_ > d.blocked_timeout_s) {
    const std::string where = FormatPoint(*blocked_at_);
    blocked_at_.reset();
    motion_state_ = MotionState::kIdle;
    path_.clear();
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%.0f s", d.blocked_timeout_s);
    Finish(CommandState::kFailed, "blocked by the bumper for " +
                                      std::string(seconds) + " at " + where);
  }
}

double SimulatedRobot::battery_pct() const {
  const BatteryOptions& b = options_.battery;
  if (!(b.capacity_wh > 0)) return 0;
  const double used_pct =
      100 * battery_used_j_ / (b.capacity_wh * kJoulesPerWh);
  return std::clamp(b.start_pct - used_pct, 0.0, 100.0);
}

double SimulatedRobot::battery_voltage_v() const {
  const BatteryOptions& b = options_.battery;
  return b.empty_voltage_v +
         (b.full_voltage_v - b.empty_voltage_v) * battery_pct() / 100;
}

double SimulatedRobot::link_quality_pct() const {
  return LinkQualityPct(scenario_, segments_, Here(), options_.link);
}

std::string_view SimulatedRobot::StatusMode() const {
  switch (motion_state_) {
    case MotionState::kIdle:
      return "idle";
    case MotionState::kFollowingRoute:
    case MotionState::kGoingToPose:
    case MotionState::kFollowingPath:
      return "autonomous";
    case MotionState::kReturningHome:
      return "returning";
    case MotionState::kStopped:
      return "stopped";
  }
  return "idle";
}

// --- Commands ---

bool SimulatedRobot::LegFree(Point2 a, Point2 b, double clearance_m) const {
  return SegmentClearance(segments_, Segment{a, b}) >= clearance_m &&
         !InsideObstacle(scenario_, a) && !InsideObstacle(scenario_, b);
}

double SimulatedRobot::FirstLegClearance() const {
  // The robot may stand closer to a wall than a path may pass (it was
  // pushed there, or bumped): it may leave along any leg that gets no
  // closer than it already is.
  const double here_m = DistanceToNearestWall(segments_, Here());
  return std::min(options_.drive.path_clearance_m, here_m - 1e-9);
}

std::string SimulatedRobot::CheckTarget(Point2 p,
                                        const std::string& what) const {
  if (!IsFinite(p)) return what + " is not a finite position";
  const Rect& b = scenario_.bounds;
  if (HasArea(b) && !b.Contains(p)) {
    char bounds[96];
    std::snprintf(bounds, sizeof bounds, "x %.1f..%.1f, y %.1f..%.1f",
                  b.min_x_m, b.max_x_m, b.min_y_m, b.max_y_m);
    return what + " " + FormatPoint(p) + " is outside the map (" + bounds + ")";
  }
  if (InsideObstacle(scenario_, p)) {
    return what + " " + FormatPoint(p) + " is inside an obstacle";
  }
  const double clearance_m = DistanceToNearestWall(segments_, p);
  if (clearance_m < options_.drive.path_clearance_m) {
    return what + " " + FormatPoint(p) + " is " + FormatMetres(clearance_m) +
           " from a wall (at least " +
           FormatMetres(options_.drive.path_clearance_m) + " needed)";
  }
  return {};
}

void SimulatedRobot::Emit(const std::string& id, CommandState state,
                          std::string message) {
  CommandEvent event{id, state, std::move(message), std::nullopt};
  auto it = std::find_if(seen_.begin(), seen_.end(),
                         [&](const auto& s) { return s.first == id; });
  if (it != seen_.end()) {
    it->second = event;
  } else {
    if (seen_.size() >= kSeenCommands) seen_.erase(seen_.begin());
    seen_.emplace_back(id, event);
  }
  events_.push_back(std::move(event));
}

bool SimulatedRobot::IsResend(const std::string& id, CommandResult* result) {
  auto it = std::find_if(seen_.begin(), seen_.end(),
                         [&](const auto& s) { return s.first == id; });
  if (it == seen_.end()) return false;
  const CommandEvent& latest = it->second;
  events_.push_back(latest);
  result->accepted = latest.state != CommandState::kRejected;
  result->message =
      latest.state == CommandState::kRejected ? latest.message : "";
  return true;
}

CommandResult SimulatedRobot::Reject(const std::string& id,
                                     std::string reason) {
  Emit(id, CommandState::kRejected, reason);
  return CommandResult{false, std::move(reason)};
}

void SimulatedRobot::Finish(CommandState state, std::string message) {
  if (current_command_.empty()) return;
  const std::string id = std::move(current_command_);
  current_command_.clear();
  Emit(id, state, std::move(message));
}

CommandResult SimulatedRobot::Start(const std::string& id, MotionState state) {
  if (!current_command_.empty()) {
    Finish(CommandState::kCancelled,
           (state == MotionState::kStopped ? "stopped by command "
                                           : "superseded by command ") +
               id);
  }
  motion_state_ = state;
  blocked_at_.reset();
  current_command_ = id;
  Emit(id, CommandState::kAccepted, "");
  Emit(id, CommandState::kRunning, "");
  return CommandResult{true, ""};
}

CommandResult SimulatedRobot::GoToPose(std::string command_id, Point2 target,
                                       std::optional<double> yaw_rad) {
  CommandResult result;
  if (IsResend(command_id, &result)) return result;
  if (command_id.empty()) return Reject(command_id, "empty command_id");
  if (battery_pct() <= 0) return Reject(command_id, "battery flat");
  if (std::string why = CheckTarget(target, "target"); !why.empty()) {
    return Reject(command_id, std::move(why));
  }
  if (yaw_rad && !std::isfinite(*yaw_rad)) {
    return Reject(command_id, "yaw_rad is not finite");
  }
  if (!LegFree(Here(), target, FirstLegClearance())) {
    return Reject(command_id, "no line-of-sight path to " +
                                  FormatPoint(target) +
                                  "; planning comes with the planner");
  }
  path_ = {target};
  path_index_ = 0;
  goal_yaw_rad_.reset();
  if (yaw_rad) goal_yaw_rad_ = NormalizeAngle(*yaw_rad);
  return Start(command_id, MotionState::kGoingToPose);
}

CommandResult SimulatedRobot::FollowPath(std::string command_id,
                                         std::vector<Point2> path,
                                         bool odometry_frame) {
  CommandResult result;
  if (IsResend(command_id, &result)) return result;
  if (command_id.empty()) return Reject(command_id, "empty command_id");
  if (battery_pct() <= 0) return Reject(command_id, "battery flat");
  if (path.empty()) return Reject(command_id, "empty path");
  if (path.size() > kMaxPathPoints) {
    return Reject(command_id, "path has " + std::to_string(path.size()) +
                                  " points (at most " +
                                  std::to_string(kMaxPathPoints) + ")");
  }
  // The checks are on where the points lie in the world now.
  std::vector<Point2> in_world = path;
  if (odometry_frame) {
    // Both poses of the same moment: the odometry is a 10 Hz sample.
    const mapping::Pose2D world_from_odometry = mapping::Compose(
        true_at_last_odometry_, mapping::Inverse(odometry_pose_));
    for (auto& p : in_world) {
      const mapping::Pose2D w =
          mapping::Compose(world_from_odometry, {p.x_m, p.y_m, 0});
      p = {w.x_m, w.y_m};
    }
  }
  // Leading points the robot stands on are reached already (a planner's
  // path starts where the robot is, and it may stand closer to a wall than
  // a path may pass).
  std::size_t reached = 0;
  while (reached + 1 < in_world.size() &&
         Distance(Here(), in_world[reached]) <
             options_.drive.waypoint_tolerance_m) {
    ++reached;
  }
  const auto skip = static_cast<std::ptrdiff_t>(reached);
  path.erase(path.begin(), path.begin() + skip);
  in_world.erase(in_world.begin(), in_world.begin() + skip);
  for (std::size_t i = 0; i < in_world.size(); ++i) {
    const std::string name = "path[" + std::to_string(i + reached) + "]";
    if (std::string why = CheckTarget(in_world[i], name); !why.empty()) {
      return Reject(command_id, std::move(why));
    }
    const bool first = i == 0;
    if (!LegFree(
            first ? Here() : in_world[i - 1], in_world[i],
            first ? FirstLegClearance() : options_.drive.path_clearance_m)) {
      const Point2 from = first ? Here() : in_world[i - 1];
      std::ostringstream why;
      why << "the leg from "
          << (first ? std::string("the robot's position")
                    : "path[" + std::to_string(i - 1 + reached) + "]")
          << " to " << name << " (" << FormatPoint(from) << " to "
          << FormatPoint(in_world[i]) << " in the site frame) passes "
          << std::fixed << std::setprecision(2)
          << SegmentClearance(segments_, Segment{from, in_world[i]})
          << " m from a wall (at least " << options_.drive.path_clearance_m
          << " m needed), or through an obstacle";
      return Reject(command_id, why.str());
    }
  }
  path_ = std::move(path);
  path_index_ = 0;
  path_in_odometry_ = odometry_frame;
  path_origin_ =
      odometry_frame ? Point2{odometry_pose_.x_m, odometry_pose_.y_m} : Here();
  path_length_m_ = Distance(path_origin_, path_.front());
  for (std::size_t i = 1; i < path_.size(); ++i) {
    path_length_m_ += Distance(path_[i - 1], path_[i]);
  }
  reported_progress_pct_ = 0;
  goal_yaw_rad_.reset();
  return Start(command_id, MotionState::kFollowingPath);
}

CommandResult SimulatedRobot::Stop(std::string command_id) {
  CommandResult result;
  if (IsResend(command_id, &result)) return result;
  if (command_id.empty()) return Reject(command_id, "empty command_id");
  path_.clear();
  goal_yaw_rad_.reset();
  return Start(command_id, MotionState::kStopped);
}

CommandResult SimulatedRobot::ReturnHome(std::string command_id) {
  CommandResult result;
  if (IsResend(command_id, &result)) return result;
  if (command_id.empty()) return Reject(command_id, "empty command_id");
  if (battery_pct() <= 0) return Reject(command_id, "battery flat");
  // The trail backwards, from here to the start; then greedy short cuts:
  // from each point on to the farthest later one in line of sight, or else
  // to the next crumb (the robot's own track, always drivable).
  std::vector<Point2> trail = {Here()};
  trail.insert(trail.end(), breadcrumbs_.rbegin(), breadcrumbs_.rend());
  std::vector<Point2> path;
  std::size_t i = 0;
  while (i + 1 < trail.size()) {
    const double clearance_m =
        i == 0 ? FirstLegClearance() : options_.drive.path_clearance_m;
    std::size_t next = i + 1;
    const std::size_t last = std::min(trail.size() - 1, i + kShortcutLookahead);
    for (std::size_t j = last; j > i + 1; --j) {
      if (LegFree(trail[i], trail[j], clearance_m)) {
        next = j;
        break;
      }
    }
    path.push_back(trail[next]);
    i = next;
  }
  path_ = std::move(path);
  path_index_ = 0;
  goal_yaw_rad_ = NormalizeAngle(scenario_.start_pose.yaw_rad);
  return Start(command_id, MotionState::kReturningHome);
}

CommandResult SimulatedRobot::Explore(std::string command_id) {
  CommandResult result;
  if (IsResend(command_id, &result)) return result;
  if (command_id.empty()) return Reject(command_id, "empty command_id");
  if (battery_pct() <= 0) return Reject(command_id, "battery flat");
  const std::vector<Point2>& route = scenario_.route;
  if (route.empty()) return Reject(command_id, "the scenario has no route");
  const Point2 here = Here();
  const double clearance_m = FirstLegClearance();
  std::optional<std::size_t> from;
  if (route_started_ && !route_done_ && next_waypoint_ < route.size() &&
      LegFree(here, route[next_waypoint_], clearance_m)) {
    from = next_waypoint_;  // Resume the interrupted route.
  } else {
    double best_m = kNoHit;
    for (std::size_t k = 0; k < route.size(); ++k) {
      const double d = Distance(here, route[k]);
      if (d < best_m && LegFree(here, route[k], clearance_m)) {
        best_m = d;
        from = k;
      }
    }
  }
  if (!from) {
    return Reject(command_id,
                  "no route waypoint in line of sight; planning comes with "
                  "the planner");
  }
  next_waypoint_ = *from;
  route_done_ = false;
  route_started_ = true;
  path_.clear();
  goal_yaw_rad_.reset();
  return Start(command_id, MotionState::kFollowingRoute);
}

std::vector<CommandEvent> SimulatedRobot::TakeCommandEvents() {
  std::vector<CommandEvent> out;
  out.swap(events_);
  return out;
}

std::optional<CommandState> SimulatedRobot::CommandStateOf(
    std::string_view command_id) const {
  for (const auto& [id, event] : seen_) {
    if (id == command_id) return event.state;
  }
  return std::nullopt;
}

void SimulatedRobot::SampleOdometry() {
  const OdometryNoise& n = options_.odometry;
  const mapping::Pose2D& a = true_at_last_odometry_;
  const mapping::Pose2D& b = true_pose_;
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  const double trans = std::hypot(dx, dy);
  const double rot1 =
      trans < 1e-9 ? 0.0 : NormalizeAngle(std::atan2(dy, dx) - a.yaw_rad);
  const double rot2 = NormalizeAngle(b.yaw_rad - a.yaw_rad - rot1);

  const double rot1_m =
      rot1 + motion_noise_.Gaussian(
                 std::sqrt(n.alpha1 * rot1 * rot1 + n.alpha2 * trans * trans));
  const double trans_m =
      trans * (1 + n.wheel_scale_error) +
      motion_noise_.Gaussian(std::sqrt(n.alpha3 * trans * trans +
                                       n.alpha4 * (rot1 * rot1 + rot2 * rot2)));
  const double rot2_m =
      rot2 +
      motion_noise_.Gaussian(
          std::sqrt(n.alpha1 * rot2 * rot2 + n.alpha2 * trans * trans)) +
      n.yaw_bias_rad_per_m * trans;

  const double heading = odometry_pose_.yaw_rad + rot1_m;
  odometry_pose_.x_m += trans_m * std::cos(heading);
  odometry_pose_.y_m += trans_m * std::sin(heading);
  odometry_pose_.yaw_rad = NormalizeAngle(heading + rot2_m);
  odom_v_mps_ = trans_m / since_odometry_s_;
  odom_w_radps_ = (rot1_m + rot2_m) / since_odometry_s_;

  true_at_last_odometry_ = true_pose_;
  since_odometry_s_ = 0;
}

mapping::LaserScan SimulatedRobot::ScanLaser() {
  const LaserOptions& o = options_.laser;
  mapping::LaserScan scan;
  scan.stamp = Now();
  scan.angle_min_rad = o.angle_min_rad;
  scan.angle_max_rad = o.angle_max_rad;
  scan.angle_increment_rad =
      o.beam_count > 1
          ? (o.angle_max_rad - o.angle_min_rad) / (o.beam_count - 1)
          : 0.0;
  scan.time_increment_s = 0;  // All beams from the pose at the stamp.
  scan.scan_time_s = o.scan_period_s;
  scan.range_min_m = o.range_min_m;
  scan.range_max_m = o.range_max_m;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const Point2 origin{true_pose_.x_m, true_pose_.y_m};
  scan.ranges_m.reserve(static_cast<std::size_t>(std::max(o.beam_count, 0)));
  for (int i = 0; i < o.beam_count; ++i) {
    const double angle =
        true_pose_.yaw_rad + scan.AngleOf(static_cast<std::size_t>(i));
    const RayHit hit = CastRay(segments_, origin, angle, o.range_max_m);
    // Draw the same amount of noise per beam whatever happens.
    const double u = laser_noise_.Uniform();
    const double g = laser_noise_.Gaussian(1.0);
    if (!hit.hit()) {
      scan.ranges_m.push_back(kInf);
      continue;
    }
    double p_drop = o.dropout_probability;
    if (hit.cos_incidence < kCosGrazing)
      p_drop += o.grazing_dropout_probability;
    if (u < p_drop) {
      scan.ranges_m.push_back(kInf);
      continue;
    }
    const double r =
        hit.range_m + g * (o.noise_sigma_m + o.noise_sigma_per_m * hit.range_m);
    if (r < o.range_min_m) {
      scan.ranges_m.push_back(-kInf);
    } else if (r > o.range_max_m) {
      scan.ranges_m.push_back(kInf);
    } else {
      scan.ranges_m.push_back(static_cast<float>(r));
    }
  }
  return scan;
}

std::vector<GasReading> SimulatedRobot::ReadGasSensors() {
  std::vector<GasReading> readings;
  readings.reserve(gas_sensors_.size());
  for (GasSensor& sensor : gas_sensors_) {
    readings.push_back(
        GasReading{sensor.spec().gas, sensor.spec().unit, sensor.Read()});
  }
  return readings;
}

double SimulatedRobot::ReadCompassYaw() {
  return NormalizeAngle(
      true_pose_.yaw_rad + options_.compass_bias_rad +
      compass_noise_.Gaussian(options_.compass_noise_sigma_rad));
}

std::optional<GpsFix> SimulatedRobot::ReadGps() const {
  if (!UnderSky(scenario_, Point2{true_pose_.x_m, true_pose_.y_m})) {
    return std::nullopt;
  }
  return GpsFix{.x_m = true_pose_.x_m + gps_error_x_m_,
                .y_m = true_pose_.y_m + gps_error_y_m_,
                .sigma_m = options_.gps_noise_sigma_m};
}

}  // namespace canary::sim
