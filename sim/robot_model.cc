#include "sim/robot_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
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

}  // namespace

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
  const std::vector<Point2>& route = scenario_.route;
  const Point2 here{true_pose_.x_m, true_pose_.y_m};
  while (next_waypoint_ < route.size() &&
         Distance(here, route[next_waypoint_]) < d.waypoint_tolerance_m) {
    ++next_waypoint_;
  }
  if (next_waypoint_ >= route.size()) {
    route_done_ = true;
    return;
  }
  const Point2 target = route[next_waypoint_];
  const double dist = Distance(here, target);
  const double bearing =
      std::atan2(target.y_m - here.y_m, target.x_m - here.x_m);
  const double error = NormalizeAngle(bearing - true_pose_.yaw_rad);
  *w_cmd_radps = std::clamp(d.heading_gain_per_s * error,
                            -d.max_turn_rate_radps, d.max_turn_rate_radps);

  // Speed through the waypoint: full if the route goes straight on, 0 if it
  // turns by turn_in_place_rad or more, or if it is the last one.
  double corner_speed = 0;
  if (next_waypoint_ + 1 < route.size()) {
    const Point2 after = route[next_waypoint_ + 1];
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
  if ((dx != 0 || dy != 0) && Blocked(next)) {
    v_mps_ = 0;  // Bumper: the turn still happens, the move does not.
    ++collision_steps_;
  } else {
    true_pose_.x_m = next.x_m;
    true_pose_.y_m = next.y_m;
    distance_m_ += std::hypot(dx, dy);
  }
  true_pose_.yaw_rad = NormalizeAngle(yaw0 + dyaw);
  elapsed_s_ += h_s;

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
