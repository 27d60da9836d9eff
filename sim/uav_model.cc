#include "sim/uav_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace canary::sim {
namespace {

constexpr double kReferenceHeightM = 0.5;

double WrapAngle(double a) { return std::remainder(a, 2 * std::numbers::pi); }

}  // namespace

double GasHeightFactor(std::string_view gas, double z_m, double roof_m) {
  const double top = roof_m > kReferenceHeightM + 0.5 ? roof_m : 6.0;
  if (gas == "CH4") {
    const double f = std::clamp(
        (z_m - kReferenceHeightM) / (top - kReferenceHeightM), 0.0, 1.0);
    return 1 + 1.5 * f;
  }
  if (gas == "H2S") {
    return std::min(1.2, std::exp(-(z_m - kReferenceHeightM) / 2.0));
  }
  return 1;
}

SimulatedUav::SimulatedUav(Scenario scenario, UavOptions options)
    : scenario_(std::move(scenario)),
      options_(std::move(options)),
      walls_(WallSegments(scenario_)),
      gas_field_(scenario_),
      motion_noise_(options_.seed * 31 + 1),
      depth_noise_(options_.seed * 31 + 2),
      compass_noise_(options_.seed * 31 + 3),
      gps_noise_(options_.seed * 31 + 4) {
  true_pose_ = {scenario_.start_pose.x_m + options_.start_offset_x_m,
                scenario_.start_pose.y_m + options_.start_offset_y_m, 0,
                scenario_.start_pose.yaw_rad};
  odometry_pose_ = true_pose_;
  home_ = true_pose_;
  std::uint64_t k = 0;
  for (const GasSensorSpec& spec : options_.gas_sensors) {
    gas_sensors_.emplace_back(spec, options_.seed * 131 + (++k));
    const auto c =
        gas_field_.Concentration(spec.gas, true_pose_.x_m, true_pose_.y_m, 0);
    gas_sensors_.back().Settle(c.value_or(0));
  }
  if (options_.fly_route_at_start) {
    std::vector<std::array<double, 3>> targets;
    const double h = options_.cruise_altitude_m;
    targets.push_back({true_pose_.x_m, true_pose_.y_m, h});  // Take off.
    for (const Point2& p : scenario_.route)
      targets.push_back({p.x_m, p.y_m, h});
    SetTargets(std::move(targets), Mode::kRoute, "");
  }
}

Time SimulatedUav::Now() const {
  return options_.start_time +
         std::chrono::nanoseconds(static_cast<int64_t>(t_s_ * 1e9));
}

void SimulatedUav::SetTargets(std::vector<std::array<double, 3>> targets,
                              Mode mode, const std::string& command_id) {
  if (!command_id_.empty()) {
    FinishCommand(CommandState::kCancelled, "replaced by a newer command");
  }
  targets_ = std::move(targets);
  next_target_ = 0;
  mode_ = mode;
  command_id_ = command_id;
  if (!command_id.empty()) {
    events_.push_back({command_id, CommandState::kAccepted, "", std::nullopt});
    events_.push_back({command_id, CommandState::kRunning, "", 0.0});
  }
}

void SimulatedUav::FinishCommand(CommandState state,
                                 const std::string& message) {
  if (command_id_.empty()) return;
  events_.push_back(
      {command_id_, state, message,
       state == CommandState::kDone ? std::optional(100.0) : std::nullopt});
  command_id_.clear();
}

void SimulatedUav::GoToPose(const std::string& id, double x_m, double y_m) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) {
    Reject(id, "the goal is not finite");
    return;
  }
  const double h = std::max(true_pose_.z_m, options_.cruise_altitude_m);
  SetTargets({{true_pose_.x_m, true_pose_.y_m, h}, {x_m, y_m, h}}, Mode::kGoTo,
             id);
}

void SimulatedUav::FollowPath(const std::string& id,
                              const std::vector<std::array<double, 2>>& path_m) {
  if (path_m.empty()) {
    Reject(id, "the path is empty");
    return;
  }
  const double h = std::max(true_pose_.z_m, options_.cruise_altitude_m);
  std::vector<std::array<double, 3>> targets = {
      {true_pose_.x_m, true_pose_.y_m, h}};
  for (const auto& p : path_m) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1])) {
      Reject(id, "a path point is not finite");
      return;
    }
    targets.push_back({p[0], p[1], h});
  }
  SetTargets(std::move(targets), Mode::kGoTo, id);
}

void SimulatedUav::Stop(const std::string& id) {
  if (!command_id_.empty()) {
    FinishCommand(CommandState::kCancelled, "stopped by the operator");
  }
  targets_.clear();
  mode_ = true_pose_.z_m > 0.05 ? Mode::kHold : Mode::kLanded;
  events_.push_back({id, CommandState::kAccepted, "", std::nullopt});
  events_.push_back({id, CommandState::kDone, "hovering in place", 100.0});
}

void SimulatedUav::ReturnHome(const std::string& id) {
  const double h = std::max(true_pose_.z_m, options_.cruise_altitude_m);
  SetTargets({{true_pose_.x_m, true_pose_.y_m, h},
              {home_.x_m, home_.y_m, h},
              {home_.x_m, home_.y_m, 0}},
             Mode::kReturn, id);
}

void SimulatedUav::Reject(const std::string& id, const std::string& why) {
  events_.push_back({id, CommandState::kRejected, why, std::nullopt});
}

std::vector<CommandEvent> SimulatedUav::TakeCommandEvents() {
  std::vector<CommandEvent> out;
  out.swap(events_);
  return out;
}

void SimulatedUav::Step(double dt_s) {
  t_s_ += dt_s;
  double vx = 0, vy = 0, vz = 0;
  if (next_target_ < targets_.size()) {
    const auto& goal = targets_[next_target_];
    const double dx = goal[0] - true_pose_.x_m, dy = goal[1] - true_pose_.y_m,
                 dz = goal[2] - true_pose_.z_m;
    const double horizontal = std::hypot(dx, dy);
    if (horizontal < options_.waypoint_tolerance_m && std::abs(dz) < 0.05) {
      if (goal[2] <= 0) true_pose_.z_m = 0;  // Touched down.
      ++next_target_;
      const Mode finished = mode_;
      if (!command_id_.empty() && targets_.size() > 1) {
        events_.push_back(
            {command_id_, CommandState::kRunning, "",
             100.0 * next_target_ / static_cast<double>(targets_.size())});
      }
      if (next_target_ >= targets_.size()) {
        FinishCommand(CommandState::kDone, "");
        mode_ = true_pose_.z_m > 0.05 ? Mode::kHold : Mode::kLanded;
        if (mode_ == Mode::kHold && finished == Mode::kRoute) {
          // The route is flown: come back and land.
          const double h = true_pose_.z_m;
          targets_ = {{home_.x_m, home_.y_m, h}, {home_.x_m, home_.y_m, 0}};
          next_target_ = 0;
          mode_ = Mode::kReturn;
        }
      }
    } else {
      // Climb first, then fly level and turn towards the goal.
      vz = std::clamp(dz, -options_.climb_rate_mps, options_.climb_rate_mps);
      if (horizontal > 1e-6 && std::abs(dz) < 0.3) {
        const double want = std::atan2(dy, dx);
        const double error = WrapAngle(want - true_pose_.yaw_rad);
        yaw_rate_radps_ = std::clamp(2.0 * error, -options_.max_yaw_rate_radps,
                                     options_.max_yaw_rate_radps);
        // Slow down while facing away, and near the goal.
        const double speed = std::min(options_.cruise_speed_mps, horizontal) *
                             std::max(0.0, std::cos(error));
        vx = speed * dx / horizontal;
        vy = speed * dy / horizontal;
      } else {
        yaw_rate_radps_ = 0;
      }
    }
  }
  if (next_target_ >= targets_.size()) yaw_rate_radps_ = 0;
  true_pose_.x_m += vx * dt_s;
  true_pose_.y_m += vy * dt_s;
  true_pose_.z_m = std::max(0.0, true_pose_.z_m + vz * dt_s);
  true_pose_.yaw_rad = WrapAngle(true_pose_.yaw_rad + yaw_rate_radps_ * dt_s);
  speed_mps_ = std::hypot(vx, vy);
  const double moved = std::sqrt(vx * vx + vy * vy + vz * vz) * dt_s;
  flown_m_ += moved;
  if (true_pose_.z_m > 0.05) flying_s_ += dt_s;
  // Odometry: the true motion plus a random walk that grows with the
  // distance flown.
  const double root = std::sqrt(moved);
  odometry_pose_.x_m +=
      vx * dt_s +
      motion_noise_.Gaussian(options_.odometry_drift_m_per_sqrt_m * root);
  odometry_pose_.y_m +=
      vy * dt_s +
      motion_noise_.Gaussian(options_.odometry_drift_m_per_sqrt_m * root);
  odometry_pose_.z_m = true_pose_.z_m;  // A rangefinder: good to 2 cm.
  odometry_pose_.yaw_rad =
      WrapAngle(odometry_pose_.yaw_rad + yaw_rate_radps_ * dt_s +
                motion_noise_.Gaussian(
                    options_.odometry_yaw_drift_rad_per_sqrt_m * root));
  for (GasSensor& s : gas_sensors_) {
    const auto c = gas_field_.Concentration(s.spec().gas, true_pose_.x_m,
                                            true_pose_.y_m, t_s_);
    s.Update(c.value_or(0) * GasHeightFactor(s.spec().gas, true_pose_.z_m,
                                             scenario_.roof_height_m),
             dt_s);
  }
}

std::vector<std::array<float, 3>> SimulatedUav::ReadDepthCloud() {
  const DepthCameraOptions& d = options_.depth;
  std::vector<std::array<float, 3>> points;
  points.reserve(static_cast<size_t>(d.columns) * d.rows);
  const Point2 origin{true_pose_.x_m, true_pose_.y_m};
  const bool roofed =
      scenario_.roof_height_m > 0 && !UnderSky(scenario_, origin);
  const double cy = std::cos(true_pose_.yaw_rad),
               sy = std::sin(true_pose_.yaw_rad);
  for (int r = 0; r < d.rows; ++r) {
    const double elevation =
        d.pitch_rad + d.vertical_fov_rad * (0.5 - (r + 0.5) / d.rows);
    for (int c = 0; c < d.columns; ++c) {
      const double azimuth =
          d.horizontal_fov_rad * (0.5 - (c + 0.5) / d.columns);
      // Direction in the base frame, then the site frame.
      const double bx = std::cos(elevation) * std::cos(azimuth);
      const double by = std::cos(elevation) * std::sin(azimuth);
      const double bz = std::sin(elevation);
      const double dx = cy * bx - sy * by, dy = sy * bx + cy * by, dz = bz;
      const double horizontal = std::hypot(dx, dy);
      double t = kNoHit;
      if (horizontal > 1e-6) {
        const RayHit hit = CastRay(walls_, origin, std::atan2(dy, dx),
                                   d.max_range_m * horizontal);
        if (hit.hit()) {
          const double tw = hit.range_m / horizontal;
          const double z = true_pose_.z_m + tw * dz;
          if (z >= 0 && z <= scenario_.wall_height_m) t = tw;
        }
      }
      if (dz < -1e-6) t = std::min(t, -true_pose_.z_m / dz);
      if (roofed && dz > 1e-6) {
        t = std::min(t, (scenario_.roof_height_m - true_pose_.z_m) / dz);
      }
      if (!(t >= d.min_range_m && t <= d.max_range_m)) continue;
      const double range =
          t + depth_noise_.Gaussian(d.noise_sigma_m + d.noise_per_m2 * t * t);
      points.push_back({static_cast<float>(bx * range),
                        static_cast<float>(by * range),
                        static_cast<float>(bz * range)});
    }
  }
  return points;
}

std::vector<GasReading> SimulatedUav::ReadGasSensors() {
  std::vector<GasReading> out;
  for (GasSensor& s : gas_sensors_) {
    out.push_back({s.spec().gas, s.spec().unit, s.Read()});
  }
  return out;
}

double SimulatedUav::ReadCompassYaw() {
  return WrapAngle(true_pose_.yaw_rad +
                   compass_noise_.Gaussian(options_.compass_noise_sigma_rad));
}

std::optional<SimulatedUav::GpsFix3> SimulatedUav::ReadGps() {
  if (!UnderSky(scenario_, {true_pose_.x_m, true_pose_.y_m})) {
    return std::nullopt;
  }
  const double s = options_.gps_noise_sigma_m;
  return GpsFix3{true_pose_.x_m + gps_noise_.Gaussian(s),
                 true_pose_.y_m + gps_noise_.Gaussian(s),
                 true_pose_.z_m + gps_noise_.Gaussian(2 * s), s};
}

double SimulatedUav::battery_pct() const {
  return std::clamp(100.0 * (1 - flying_s_ / options_.endurance_s), 0.0, 100.0);
}

std::string_view SimulatedUav::StatusMode() const {
  switch (mode_) {
    case Mode::kRoute:
    case Mode::kGoTo:
      return next_target_ < targets_.size() ? "autonomous" : "idle";
    case Mode::kReturn:
      return next_target_ < targets_.size() ? "returning" : "idle";
    case Mode::kHold:
      return "stopped";
    case Mode::kLanded:
      return "idle";
  }
  return "idle";
}

}  // namespace canary::sim
