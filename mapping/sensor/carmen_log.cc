#include "mapping/sensor/carmen_log.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace canary::mapping {
namespace {

constexpr std::size_t kMaxBeams = 8192;

std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() &&
           (line[i] == ' ' || line[i] == '\t' || line[i] == '\r'))
      ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' &&
           line[i] != '\r')
      ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

bool ToDouble(std::string_view s, double* out) {
  // std::from_chars for double is in GCC 11+.
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() &&
         std::isfinite(*out);
}

class Reader {
 public:
  Reader(const std::vector<std::string_view>& f, std::string_view type)
      : f_(f), type_(type) {}
  bool Next(double* v) {
    if (i_ >= f_.size()) return Fail("is truncated");
    if (!ToDouble(f_[i_], v))
      return Fail("has a bad number '" + std::string(f_[i_]) + "'");
    ++i_;
    return true;
  }
  bool Skip(std::size_t n) {
    if (i_ + n > f_.size()) return Fail("is truncated");
    i_ += n;
    return true;
  }
  bool Fail(const std::string& what) {
    if (error_.empty()) error_ = std::string(type_) + " line " + what;
    return false;
  }
  const std::string& error() const { return error_; }

 private:
  const std::vector<std::string_view>& f_;
  std::string_view type_;
  std::size_t i_ = 1;
  std::string error_;
};

bool ReadRanges(Reader& r, double count, double max_range_m, LaserScan* scan) {
  if (count < 1 || count > kMaxBeams || count != std::floor(count)) {
    return r.Fail("has an impossible beam count");
  }
  for (int i = 0; i < static_cast<int>(count); ++i) {
    double v;
    if (!r.Next(&v)) return false;
    scan->ranges_m.push_back(v >= max_range_m || v < 0
                                 ? std::numeric_limits<float>::infinity()
                                 : static_cast<float>(v));
  }
  return true;
}

}  // namespace

Result<std::optional<CarmenRecord>> ParseCarmenLine(std::string_view line,
                                                    double max_range_m) {
  const auto f = Fields(line);
  if (f.empty() || f[0][0] == '#') return std::optional<CarmenRecord>();
  const std::string_view type = f[0];
  Reader r(f, type);
  if (type == "FLASER") {
    CarmenLaser m;
    double n;
    if (!r.Next(&n) || !ReadRanges(r, n, max_range_m, &m.scan) ||
        !r.Next(&m.laser_pose.x_m) || !r.Next(&m.laser_pose.y_m) ||
        !r.Next(&m.laser_pose.yaw_rad) || !r.Next(&m.odometry_pose.x_m) ||
        !r.Next(&m.odometry_pose.y_m) || !r.Next(&m.odometry_pose.yaw_rad)) {
      return MakeError("bad_carmen_line", r.error());
    }
    if (!r.Next(&m.ipc_timestamp_s) || !r.Skip(1) ||
        !r.Next(&m.logger_timestamp_s)) {
      return MakeError("bad_carmen_line", r.error());
    }
    const auto beams = m.scan.ranges_m.size();
    m.scan.angle_min_rad = -M_PI / 2;
    m.scan.angle_increment_rad = beams % 2 == 1
                                     ? M_PI / static_cast<double>(beams - 1)
                                     : M_PI / static_cast<double>(beams);
    if (beams == 1) m.scan.angle_increment_rad = 0;
    m.scan.angle_max_rad = m.scan.AngleOf(beams - 1);
    m.scan.range_min_m = 0.0;
    m.scan.range_max_m = max_range_m;
    return std::optional<CarmenRecord>(std::move(m));
  }
  if (type == "ROBOTLASER1") {
    CarmenLaser m;
    double laser_type, start, fov, res, max_range, accuracy, remission_mode, n,
        remissions;
    if (!r.Next(&laser_type) || !r.Next(&start) || !r.Next(&fov) ||
        !r.Next(&res) || !r.Next(&max_range) || !r.Next(&accuracy) ||
        !r.Next(&remission_mode) || !r.Next(&n) ||
        !ReadRanges(r, n, std::min(max_range, max_range_m), &m.scan) ||
        !r.Next(&remissions)) {
      return MakeError("bad_carmen_line", r.error());
    }
    if (remissions < 0 || remissions > kMaxBeams ||
        !r.Skip(static_cast<std::size_t>(remissions))) {
      return MakeError("bad_carmen_line",
                       "ROBOTLASER1 line has bad remissions");
    }
    double tv, rv, fsd, ssd, turn;
    if (!r.Next(&m.laser_pose.x_m) || !r.Next(&m.laser_pose.y_m) ||
        !r.Next(&m.laser_pose.yaw_rad) || !r.Next(&m.odometry_pose.x_m) ||
        !r.Next(&m.odometry_pose.y_m) || !r.Next(&m.odometry_pose.yaw_rad) ||
        !r.Next(&tv) || !r.Next(&rv) || !r.Next(&fsd) || !r.Next(&ssd) ||
        !r.Next(&turn) || !r.Next(&m.ipc_timestamp_s) || !r.Skip(1) ||
        !r.Next(&m.logger_timestamp_s)) {
      return MakeError("bad_carmen_line", r.error());
    }
    m.scan.angle_min_rad = start;
    m.scan.angle_increment_rad = res;
    m.scan.angle_max_rad = m.scan.AngleOf(m.scan.ranges_m.size() - 1);
    m.scan.range_min_m = 0.0;
    m.scan.range_max_m = std::min(max_range, max_range_m);
    return std::optional<CarmenRecord>(std::move(m));
  }
  if (type == "ODOM") {
    CarmenOdometry o;
    double accel, ipc;
    if (!r.Next(&o.pose.x_m) || !r.Next(&o.pose.y_m) ||
        !r.Next(&o.pose.yaw_rad) || !r.Next(&o.linear_mps) ||
        !r.Next(&o.angular_radps) || !r.Next(&accel) || !r.Next(&ipc) ||
        !r.Skip(1) || !r.Next(&o.logger_timestamp_s)) {
      return MakeError("bad_carmen_line", r.error());
    }
    return std::optional<CarmenRecord>(o);
  }
  return std::optional<CarmenRecord>();
}

}  // namespace canary::mapping
