#include "robot-link/protocol/codec.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>

#include "mapping/gas/sensor_calibration.h"

namespace canary::robot_link {
namespace {

using Json = nlohmann::json;

// Reads fields of one JSON object; the first failure is kept and later reads
// become no-ops, so decoders read top to bottom and check once.
// Marks a number that is not JSON (NaN, Infinity, 1e999) in a frame that
// was parsed only after MarkNonFinite rewrote it: such a field is refused by
// name, not the whole frame as unreadable.
constexpr char kNonFiniteMark = '\x01';

bool IsNonFiniteMark(const Json& j) {
  return j.is_string() && !j.get_ref<const std::string&>().empty() &&
         j.get_ref<const std::string&>()[0] == kNonFiniteMark;
}

class FieldReader {
 public:
  // 'marks': the frame went through MarkNonFinite, so a marked string is a
  // number that was not finite.
  FieldReader(const Json& object, std::string prefix, bool marks = false)
      : object_(object), prefix_(std::move(prefix)), marks_(marks) {}

  // A reader of the object 'object' nested under 'prefix'.
  FieldReader Nested(const Json& object, std::string prefix) const {
    return FieldReader(object, std::move(prefix), marks_);
  }

  bool ok() const { return !error_; }
  const Error& error() const { return *error_; }
  // A nested reader's failure becomes this one's (the first one kept).
  void Take(const FieldReader& nested) {
    if (!error_ && !nested.ok()) error_ = nested.error();
  }
  void Fail(const std::string& field, const std::string& what) {
    if (!error_)
      error_ = Error{"bad_field", "field '" + prefix_ + field + "' " + what};
  }

  const Json* Find(const std::string& name, bool required) {
    if (error_) return nullptr;
    auto it = object_.find(name);
    if (it == object_.end() || it->is_null()) {
      if (required) Fail(name, "is missing");
      return nullptr;
    }
    return &*it;
  }

  double Number(const std::string& name, double min, double max,
                std::optional<double> fallback = {}) {
    const Json* j = Find(name, !fallback.has_value());
    if (j == nullptr) return fallback.value_or(0);
    if (!j->is_number()) {
      if (marks_ && IsNonFiniteMark(*j)) {
        Fail(name, "must be a finite number, not " +
                       j->get_ref<const std::string&>().substr(1));
      } else {
        Fail(name, "must be a number");
      }
      return min;
    }
    const double v = j->get<double>();
    // A refused value is never handed back: callers may cast it.
    if (!std::isfinite(v)) {
      Fail(name, "must be finite");
      return min;
    }
    if (v < min || v > max) {
      Fail(name, "out of range [" + Num(min) + ", " + Num(max) + "]");
      return std::clamp(v, min, max);
    }
    return v;
  }

  std::string String(const std::string& name, std::size_t max_len,
                     bool required = true) {
    const Json* j = Find(name, required);
    if (j == nullptr) return {};
    if (!j->is_string()) {
      Fail(name, "must be a string");
      return {};
    }
    std::string s = j->get<std::string>();
    if (s.size() > max_len)
      Fail(name, "longer than " + std::to_string(max_len));
    if (required && s.empty()) Fail(name, "is empty");
    return s;
  }

  // A string that must be one of 'allowed'; "" when absent and optional.
  std::string Enum(const std::string& name,
                   std::initializer_list<std::string_view> allowed,
                   bool required = true) {
    return Enum(name, std::span(allowed.begin(), allowed.size()), required);
  }
  std::string Enum(const std::string& name,
                   std::span<const std::string_view> allowed,
                   bool required = true) {
    const std::string s = String(name, 32, required);
    if (!ok() || (s.empty() && !required)) return s;
    if (std::find(allowed.begin(), allowed.end(), s) == allowed.end()) {
      std::string list;
      for (auto a : allowed)
        list += (list.empty() ? "" : ", ") + std::string(a);
      Fail(name, "must be one of " + list);
    }
    return s;
  }

  // An integral number in [min, max].
  int64_t Integer(const std::string& name, int64_t min, int64_t max,
                  std::optional<int64_t> fallback = {}) {
    const double v =
        Number(name, static_cast<double>(min), static_cast<double>(max),
               fallback ? std::optional<double>(static_cast<double>(*fallback))
                        : std::nullopt);
    if (ok() && v != std::floor(v)) Fail(name, "must be an integer");
    return ok() ? static_cast<int64_t>(v) : 0;
  }

  // An array of exactly N finite numbers, each within [-limit, limit].
  template <std::size_t N>
  std::optional<std::array<double, N>> Numbers(const std::string& name,
                                               double limit, bool required) {
    const Json* j = Find(name, required);
    if (j == nullptr) return std::nullopt;
    if (!j->is_array() || j->size() != N) {
      Fail(name, "must be an array of " + std::to_string(N) + " numbers");
      return std::nullopt;
    }
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      const Json& v = (*j)[i];
      if (!v.is_number() || !std::isfinite(v.get<double>()) ||
          std::abs(v.get<double>()) > limit) {
        Fail(name, "entries must be finite numbers within +-" + Num(limit));
        return std::nullopt;
      }
      out[i] = v.get<double>();
    }
    return out;
  }

  std::optional<double> OptionalNumber(const std::string& name, double min,
                                       double max) {
    if (Find(name, false) == nullptr) return std::nullopt;
    return Number(name, min, max);
  }

 private:
  static std::string Num(double v) {
    Json j = v;
    return j.dump();
  }
  const Json& object_;
  std::string prefix_;
  bool marks_ = false;
  std::optional<Error> error_;
};

bool IsToken(std::string_view s, std::size_t max_len) {
  if (s.empty() || s.size() > max_len) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

constexpr double kMaxExtentM = 1e5;               // 100 km: beyond any site.
constexpr double kMaxUnixSeconds = 4102444800.0;  // 2100: fits int64 ns.
constexpr double kMaxSeq = 9007199254740991.0;    // 2^53 - 1.

// Every message type a robot sends, in Payload's order: the unsequenced
// ones first, the binary ones last.
constexpr std::string_view kTypeNames[] = {
    "hello",      "heartbeat",     "time_reply",   "status",     "odometry",
    "laser_scan", "imu",           "heading",      "gps",        "gas",
    "warning",    "command_state", "stereo_frame", "point_cloud"};
constexpr std::size_t kUnsequencedTypes = 3;  // hello, heartbeat, time_reply.

bool IsBinaryType(std::string_view type) {
  return type == "stereo_frame" || type == "point_cloud";
}

constexpr std::string_view kKnownSensorTypes[] = {
    "laser", "gas", "gps", "compass", "odometry", "imu", "camera", "depth"};

constexpr std::string_view kSensorKinds[] = {
    "electrochemical", "catalytic", "mox", "ndir", "pid",
    "paramagnetic",    "other"};

Result<Payload> DecodeHello(FieldReader& r) {
  const std::string kind = r.Enum("kind", {"ugv", "uav"});
  Hello hello;
  hello.kind = kind == "uav" ? RobotKind::kUav : RobotKind::kUgv;
  hello.token = r.String("token", 128);
  if (r.ok() && hello.token.size() < 16)
    r.Fail("token", "is shorter than 16 characters");
  if (const Json* sensors = r.Find("sensors", false)) {
    if (!sensors->is_array()) {
      r.Fail("sensors", "must be an array");
    } else if (sensors->size() > kMaxSensors) {
      r.Fail("sensors",
             "has more than " + std::to_string(kMaxSensors) + " entries");
    } else {
      for (std::size_t i = 0; i < sensors->size() && r.ok(); ++i) {
        const Json& s = (*sensors)[i];
        if (!s.is_object()) {
          r.Fail("sensors[" + std::to_string(i) + "]", "must be an object");
          break;
        }
        FieldReader sr =
            r.Nested(s, "data.sensors[" + std::to_string(i) + "].");
        SensorInfo info;
        info.id = sr.String("id", 32);
        // A type this station does not know is a newer robot's sensor: it
        // is listed, and its data refused by name (§ 5.1).
        info.type = sr.String("type", 32);
        if (sr.ok() && !IsToken(info.type, 32))
          sr.Fail("type", "must be 1..32 of [A-Za-z0-9_.-]");
        info.gas = sr.String("gas", 16, false);
        info.unit = sr.String("unit", 8, false);
        info.sensor_kind = sr.Enum("sensor_kind", kSensorKinds, false);
        if (const Json* cal = sr.Find("onboard_calibration", false)) {
          if (info.type != "gas") {
            sr.Fail("onboard_calibration", "is for gas sensors only");
          } else if (!cal->is_object()) {
            sr.Fail("onboard_calibration", "must be an object");
          } else {
            FieldReader cr =
                sr.Nested(*cal, "data.sensors[" + std::to_string(i) +
                                    "].onboard_calibration.");
            OnboardCalibration oc;
            // Times as every clock value of the protocol: 0 < t < 2100.
            for (auto [name, out] :
                 {std::pair{"calibrated_at", &oc.calibrated_at_s},
                  std::pair{"bump_tested_at", &oc.bump_tested_at_s}}) {
              *out = cr.OptionalNumber(name, 0, kMaxUnixSeconds);
              if (cr.ok() && *out && (**out <= 0 || **out >= kMaxUnixSeconds))
                cr.Fail(name, "must be a time after 1970 and before 2100");
            }
            if (const Json* passed = cr.Find("bump_passed", false)) {
              if (!passed->is_boolean()) {
                cr.Fail("bump_passed", "must be true or false");
              } else if (!oc.bump_tested_at_s) {
                cr.Fail("bump_passed", "needs bump_tested_at");
              } else {
                oc.bump_passed = passed->get<bool>();
              }
            }
            if (!cr.ok()) return Unexpected{cr.error()};
            info.onboard_calibration = oc;
          }
        }
        if (!sr.ok()) return Unexpected{sr.error()};
        hello.sensors.push_back(std::move(info));
      }
    }
  }
  hello.boot_id = r.String("boot_id", 64);
  if (r.ok() && !IsToken(hello.boot_id, 64))
    r.Fail("boot_id", "must be 1..64 of [A-Za-z0-9_.-]");
  hello.software = r.String("software", 64, false);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(hello)};
}

Result<Payload> DecodeHeartbeat(FieldReader& r) {
  Heartbeat h;
  h.uptime_s = r.OptionalNumber("uptime_s", 0, 1e10);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{h};
}

Result<Payload> DecodeTimeReply(FieldReader& r) {
  constexpr double kMaxStamp = 4102444800.0;
  TimeReply t;
  t.t1_s = r.Number("t1", 0, kMaxStamp);
  t.t2_s = r.Number("t2", 0, kMaxStamp);
  t.t3_s = r.Number("t3", 0, kMaxStamp);
  if (r.ok() && t.t3_s < t.t2_s) r.Fail("t3", "must not be before t2");
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{t};
}

Result<Payload> DecodeStatus(FieldReader& r) {
  RobotStatus st;
  st.battery_pct = r.Number("battery_pct", 0, 100);
  st.battery_v = r.OptionalNumber("battery_v", 0, 100);
  st.link_quality_pct = r.OptionalNumber("link_quality_pct", 0, 100);
  const std::string mode =
      r.Enum("mode", {"idle", "manual", "autonomous", "returning", "stopped",
                      "emergency_stop", "fault"});
  for (int m = 0; m <= static_cast<int>(RobotMode::kFault); ++m) {
    if (RobotModeName(static_cast<RobotMode>(m)) == mode)
      st.mode = static_cast<RobotMode>(m);
  }
  if (const Json* faults = r.Find("faults", false)) {
    if (!faults->is_array() || faults->size() > 16) {
      r.Fail("faults", "must be an array of at most 16 strings");
    } else {
      for (const Json& f : *faults) {
        if (!f.is_string() || f.get<std::string>().empty() ||
            f.get<std::string>().size() > 64) {
          r.Fail("faults", "entries must be strings of 1..64 characters");
          break;
        }
        st.faults.push_back(f.get<std::string>());
      }
    }
  }
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(st)};
}

Result<Payload> DecodeImu(FieldReader& r) {
  Imu imu;
  imu.orientation_xyzw = r.Numbers<4>("orientation_xyzw", 1.01, false);
  if (r.ok() && imu.orientation_xyzw) {
    const auto& q = *imu.orientation_xyzw;
    const double norm =
        std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (std::abs(norm - 1) > 0.01)
      r.Fail("orientation_xyzw", "must be a unit quaternion (norm within 1 %)");
  }
  if (auto w = r.Numbers<3>("angular_velocity_radps", 100, true))
    imu.angular_velocity_radps = *w;
  if (auto a = r.Numbers<3>("linear_acceleration_mps2", 1000, true))
    imu.linear_acceleration_mps2 = *a;
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{imu};
}
Result<Payload> DecodeOdometry(FieldReader& r) {
  Odometry o;
  o.x_m = r.Number("x_m", -kMaxExtentM, kMaxExtentM);
  o.y_m = r.Number("y_m", -kMaxExtentM, kMaxExtentM);
  o.z_m = r.Number("z_m", -1e4, 1e4, 0.0);
  o.yaw_rad = r.Number("yaw_rad", -4 * M_PI, 4 * M_PI);
  o.linear_mps = r.Number("linear_mps", -50, 50, 0.0);
  o.angular_radps = r.Number("angular_radps", -20, 20, 0.0);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{o};
}

Result<Payload> DecodeLaserScan(FieldReader& r) {
  LaserScanMessage m;
  m.sensor_id = r.String("sensor_id", 32);
  auto& s = m.scan;
  s.angle_min_rad = r.Number("angle_min_rad", -2 * M_PI, 2 * M_PI);
  s.angle_max_rad = r.Number("angle_max_rad", -2 * M_PI, 2 * M_PI);
  s.angle_increment_rad = r.Number("angle_increment_rad", -M_PI, M_PI);
  s.time_increment_s = r.Number("time_increment_s", 0, 1, 0.0);
  s.scan_time_s = r.Number("scan_time_s", 0, 60, 0.0);
  s.range_min_m = r.Number("range_min_m", 0, 1000);
  s.range_max_m = r.Number("range_max_m", 0, 1000);
  if (r.ok() && s.range_max_m <= s.range_min_m)
    r.Fail("range_max_m", "must exceed range_min_m");
  if (r.ok() && s.angle_increment_rad == 0)
    r.Fail("angle_increment_rad", "must not be 0");
  const Json* ranges = r.Find("ranges_m", true);
  if (ranges != nullptr) {
    if (!ranges->is_array()) {
      r.Fail("ranges_m", "must be an array");
    } else if (ranges->empty() || ranges->size() > kMaxLaserBeams) {
      r.Fail("ranges_m",
             "must have 1.." + std::to_string(kMaxLaserBeams) + " entries");
    } else {
      const double expected = std::round((s.angle_max_rad - s.angle_min_rad) /
                                         s.angle_increment_rad) +
                              1;
      if (std::abs(expected - static_cast<double>(ranges->size())) > 1) {
        r.Fail("ranges_m", "has " + std::to_string(ranges->size()) +
                               " entries but the angles imply " +
                               std::to_string(static_cast<long long>(
                                   std::clamp(expected, -1e12, 1e12))));
      }
      s.ranges_m.reserve(ranges->size());
      for (const Json& v : *ranges) {
        if (v.is_null()) {
          s.ranges_m.push_back(std::numeric_limits<float>::infinity());
        } else if (v.is_number() && std::isfinite(v.get<double>()) &&
                   v.get<double>() >= 0) {
          s.ranges_m.push_back(
              static_cast<float>(std::min(v.get<double>(), 1e30)));
        } else {
          r.Fail("ranges_m", "entries must be non-negative numbers or null");
          break;
        }
      }
    }
  }
  if (const Json* in = r.Find("intensities", false)) {
    if (!in->is_array() || (!in->empty() && in->size() != s.ranges_m.size())) {
      r.Fail("intensities", "must be an array as long as ranges_m");
    } else {
      for (const Json& v : *in) {
        if (!v.is_number() || !std::isfinite(v.get<double>())) {
          r.Fail("intensities", "entries must be finite numbers");
          break;
        }
        s.intensities.push_back(
            static_cast<float>(std::clamp(v.get<double>(), -1e30, 1e30)));
      }
    }
  }
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(m)};
}

// The fields a gas reading and a warning share.
void ReadGasFields(FieldReader& r, std::string* sensor_id, std::string* gas,
                   double* value, std::string* unit) {
  *sensor_id = r.String("sensor_id", 32);
  *gas = r.String("gas", 16);
  *value = r.Number("value", 0, 1e6);
  *unit = r.Enum("unit", {"ppm", "ppb", "%vol", "%LEL"});
  if (r.ok() && !IsToken(*gas, 16))
    r.Fail("gas", "must be a chemical formula like \"CH4\"");
  if (r.ok() && *value > mapping::MaxConcentration(*unit))
    r.Fail("value", "exceeds 100 " + *unit);
}

// The optional "odometry_pose" of a gas reading or a warning.
std::optional<ReportedPose> ReadReportedPose(FieldReader& r) {
  const Json* p = r.Find("odometry_pose", false);
  if (p == nullptr) return std::nullopt;
  if (!p->is_object()) {
    r.Fail("odometry_pose", "must be an object");
    return std::nullopt;
  }
  FieldReader pr = r.Nested(*p, "data.odometry_pose.");
  ReportedPose pose;
  pose.x_m = pr.Number("x_m", -kMaxExtentM, kMaxExtentM);
  pose.y_m = pr.Number("y_m", -kMaxExtentM, kMaxExtentM);
  pose.z_m = pr.Number("z_m", -1e4, 1e4, 0.0);
  pose.yaw_rad = pr.OptionalNumber("yaw_rad", -4 * M_PI, 4 * M_PI);
  pose.covariance = pr.Numbers<9>("covariance", 1e10, false);
  if (pr.ok() && pose.covariance &&
      ((*pose.covariance)[0] < 0 || (*pose.covariance)[4] < 0 ||
       (*pose.covariance)[8] < 0)) {
    pr.Fail("covariance", "must have a non-negative diagonal");
  }
  r.Take(pr);
  if (!r.ok()) return std::nullopt;
  return pose;
}

Result<Payload> DecodeGas(FieldReader& r) {
  GasReading g;
  const Json* raw = r.Find("raw", false);
  // With a raw signal the concentration may be left to the station.
  g.has_value = raw == nullptr || r.Find("value", false) != nullptr;
  if (g.has_value) {
    ReadGasFields(r, &g.sensor_id, &g.gas, &g.value, &g.unit);
  } else {
    g.sensor_id = r.String("sensor_id", 32);
    g.gas = r.String("gas", 16);
    g.unit = r.Enum("unit", {"ppm", "ppb", "%vol", "%LEL"});
    if (r.ok() && !IsToken(g.gas, 16))
      r.Fail("gas", "must be a chemical formula like \"CH4\"");
  }
  g.sensor_kind = r.Enum("sensor_kind", kSensorKinds, false);
  g.odometry_pose = ReadReportedPose(r);
  if (r.ok() && raw != nullptr) {
    if (!raw->is_object()) {
      r.Fail("raw", "must be an object");
    } else {
      FieldReader rr = r.Nested(*raw, "data.raw.");
      RawGasSignal s;
      s.value = rr.Number("value", -1e9, 1e9);
      s.unit = rr.Enum("unit", {"uA", "nA", "mV", "V", "ohm", "kohm"});
      s.temperature_c = rr.OptionalNumber("temperature_c", -60, 150);
      s.humidity_pct = rr.OptionalNumber("humidity_pct", 0, 100);
      s.uptime_s = rr.OptionalNumber("uptime_s", 0, 1e10);
      if (!rr.ok()) return Unexpected{rr.error()};
      g.raw = std::move(s);
    }
  }
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(g)};
}

Result<Payload> DecodeWarning(FieldReader& r) {
  Warning w;
  ReadGasFields(r, &w.sensor_id, &w.gas, &w.value, &w.unit);
  w.level = r.Enum("level", {"A1", "A2", "IDLH"});
  w.threshold = r.Number("threshold", 0, 1e6);
  w.x_m = r.Number("x_m", -kMaxExtentM, kMaxExtentM);
  w.y_m = r.Number("y_m", -kMaxExtentM, kMaxExtentM);
  w.z_m = r.Number("z_m", -1e4, 1e4, 0.0);
  w.lat_deg = r.OptionalNumber("lat_deg", -90, 90);
  w.lon_deg = r.OptionalNumber("lon_deg", -180, 180);
  if (r.ok() && w.lat_deg.has_value() != w.lon_deg.has_value())
    r.Fail("lon_deg", "and lat_deg must come together");
  w.odometry_pose = ReadReportedPose(r);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(w)};
}

Result<Payload> DecodeCommandState(FieldReader& r) {
  CommandStateReport c;
  c.command_id = r.String("command_id", 64);
  const std::string state = r.Enum("state", {"accepted", "rejected", "running",
                                             "done", "failed", "cancelled"});
  if (r.ok()) c.state = *ParseCommandState(state);
  c.message = r.String("message", 256, false);
  c.progress_pct = r.OptionalNumber("progress_pct", 0, 100);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(c)};
}

Result<Payload> DecodeGps(FieldReader& r) {
  GpsFix f;
  const double status = r.Number("status", -1, 2);
  if (r.ok() && status != std::floor(status))
    r.Fail("status", "must be an integer");
  f.status = static_cast<GpsStatus>(static_cast<int>(status));
  f.lat_deg = r.Number("lat_deg", -90, 90);
  f.lon_deg = r.Number("lon_deg", -180, 180);
  f.alt_m = r.Number("alt_m", -1e4, 1e5);
  f.covariance_type = static_cast<int>(r.Integer("covariance_type", 0, 3, 0));
  if (const Json* cov = r.Find("position_covariance_m2", false)) {
    if (!cov->is_array() || cov->size() != 9) {
      r.Fail("position_covariance_m2", "must be an array of 9 numbers");
    } else {
      for (std::size_t i = 0; i < 9; ++i) {
        const Json& v = (*cov)[i];
        if (!v.is_number() || !std::isfinite(v.get<double>())) {
          r.Fail("position_covariance_m2", "entries must be finite numbers");
          break;
        }
        f.position_covariance_m2[i] = v.get<double>();
      }
    }
  }
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{f};
}

Result<Payload> DecodeHeading(FieldReader& r) {
  Heading h;
  h.yaw_rad = r.Number("yaw_rad", -4 * M_PI, 4 * M_PI);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{h};
}

// Binary payloads: the header's data describes the blob that follows it.
Result<Payload> DecodeStereoFrame(FieldReader& r, std::string_view blob) {
  StereoFrame f;
  f.camera_id = r.String("camera_id", 32);
  f.calibration = r.String("calibration", 128);
  const std::string encoding = r.Enum("encoding", {"mono8", "png", "jpeg"});
  f.encoding = encoding == "png"    ? ImageEncoding::kPng
               : encoding == "jpeg" ? ImageEncoding::kJpeg
                                    : ImageEncoding::kMono8;
  f.width = static_cast<int>(r.Integer("width", 1, 4096));
  f.height = static_cast<int>(r.Integer("height", 1, 4096));
  const int64_t max_bytes = static_cast<int64_t>(kMaxBinaryFrameBytes);
  const int64_t left = r.Integer("left_bytes", 1, max_bytes);
  const int64_t right = r.Integer("right_bytes", 1, max_bytes);
  if (!r.ok()) return Unexpected{r.error()};
  if (f.encoding == ImageEncoding::kMono8) {
    const int64_t pixels = int64_t{f.width} * f.height;
    if (left != pixels || right != pixels) {
      return MakeError("bad_field",
                       "field 'data.left_bytes' and 'data.right_bytes' must "
                       "be width x height for mono8");
    }
  }
  if (static_cast<int64_t>(blob.size()) != left + right) {
    return MakeError("bad_binary", "blob has " + std::to_string(blob.size()) +
                                       " bytes, the header says " +
                                       std::to_string(left + right));
  }
  f.left.assign(blob.begin(), blob.begin() + left);
  f.right.assign(blob.begin() + left, blob.end());
  return Payload{std::move(f)};
}

Result<Payload> DecodePointCloud(FieldReader& r, std::string_view blob) {
  PointCloud c;
  c.sensor_id = r.String("sensor_id", 32);
  c.in_site_frame = r.Enum("frame", {"base", "site"}) == "site";
  c.has_intensity = r.Enum("fields", {"xyz", "xyzi"}) == "xyzi";
  const int64_t points =
      r.Integer("points", 1, static_cast<int64_t>(kMaxCloudPoints));
  c.width = static_cast<uint32_t>(r.Integer("width", 0, 1 << 20, 0));
  c.height = static_cast<uint32_t>(r.Integer("height", 0, 1 << 20, 0));
  if (!r.ok()) return Unexpected{r.error()};
  if ((c.width != 0 || c.height != 0) &&
      int64_t{c.width} * c.height != points) {
    return MakeError("bad_field",
                     "field 'data.width' x 'data.height' must equal points");
  }
  const std::size_t per_point = c.has_intensity ? 4 : 3;
  const std::size_t expected =
      static_cast<std::size_t>(points) * per_point * sizeof(float);
  if (blob.size() != expected) {
    return MakeError("bad_binary", "blob has " + std::to_string(blob.size()) +
                                       " bytes, " + std::to_string(points) +
                                       " points need " +
                                       std::to_string(expected));
  }
  c.values.resize(static_cast<std::size_t>(points) * per_point);
  std::memcpy(c.values.data(), blob.data(), expected);  // Little-endian host.
  for (std::size_t i = 0; i < c.values.size(); ++i) {
    const float v = c.values[i];
    if (std::isnan(v) && i % per_point == 0) {
      i += per_point - 1;  // An invalid point: the rest does not matter.
      continue;
    }
    if (!std::isfinite(v) || (i % per_point < 3 && std::abs(v) > 1000.0f)) {
      return MakeError("bad_field",
                       "point " + std::to_string(i / per_point) +
                           " has a coordinate that is not finite or beyond "
                           "1000 m");
    }
  }
  return Payload{std::move(c)};
}

Json EncodeReportedPose(const ReportedPose& p) {
  Json j = {{"x_m", p.x_m}, {"y_m", p.y_m}, {"z_m", p.z_m}};
  if (p.yaw_rad) j["yaw_rad"] = *p.yaw_rad;
  if (p.covariance) j["covariance"] = *p.covariance;
  return j;
}

Json EncodeGasFields(const std::string& sensor_id, const std::string& gas,
                     double value, const std::string& unit) {
  return {
      {"sensor_id", sensor_id}, {"gas", gas}, {"value", value}, {"unit", unit}};
}

// JSON of a payload; for binary payloads the header's data, with the blob
// appended to '*blob'.
Json EncodePayload(const Payload& payload, std::string* blob) {
  Json d = Json::object();
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, Hello>) {
          d["kind"] = RobotKindName(p.kind);
          d["token"] = p.token;
          d["boot_id"] = p.boot_id;
          if (!p.software.empty()) d["software"] = p.software;
          d["sensors"] = Json::array();
          for (const auto& s : p.sensors) {
            Json js = {{"id", s.id}, {"type", s.type}};
            if (!s.gas.empty()) js["gas"] = s.gas;
            if (!s.unit.empty()) js["unit"] = s.unit;
            if (!s.sensor_kind.empty()) js["sensor_kind"] = s.sensor_kind;
            if (const auto& oc = s.onboard_calibration) {
              Json c = Json::object();
              if (oc->calibrated_at_s)
                c["calibrated_at"] = *oc->calibrated_at_s;
              if (oc->bump_tested_at_s) {
                c["bump_tested_at"] = *oc->bump_tested_at_s;
                c["bump_passed"] = oc->bump_passed;
              }
              js["onboard_calibration"] = std::move(c);
            }
            d["sensors"].push_back(js);
          }
        } else if constexpr (std::is_same_v<T, Heartbeat>) {
          if (p.uptime_s) d["uptime_s"] = *p.uptime_s;
        } else if constexpr (std::is_same_v<T, TimeReply>) {
          d = {{"t1", p.t1_s}, {"t2", p.t2_s}, {"t3", p.t3_s}};
        } else if constexpr (std::is_same_v<T, RobotStatus>) {
          d = {{"battery_pct", p.battery_pct},
               {"mode", std::string(RobotModeName(p.mode))}};
          if (p.battery_v) d["battery_v"] = *p.battery_v;
          if (p.link_quality_pct) d["link_quality_pct"] = *p.link_quality_pct;
          if (!p.faults.empty()) d["faults"] = p.faults;
        } else if constexpr (std::is_same_v<T, Odometry>) {
          d = {{"x_m", p.x_m},
               {"y_m", p.y_m},
               {"z_m", p.z_m},
               {"yaw_rad", p.yaw_rad},
               {"linear_mps", p.linear_mps},
               {"angular_radps", p.angular_radps}};
        } else if constexpr (std::is_same_v<T, LaserScanMessage>) {
          const auto& s = p.scan;
          d = {{"sensor_id", p.sensor_id},
               {"angle_min_rad", s.angle_min_rad},
               {"angle_max_rad", s.angle_max_rad},
               {"angle_increment_rad", s.angle_increment_rad},
               {"time_increment_s", s.time_increment_s},
               {"scan_time_s", s.scan_time_s},
               {"range_min_m", s.range_min_m},
               {"range_max_m", s.range_max_m}};
          Json ranges = Json::array();
          for (float r : s.ranges_m) {
            if (std::isfinite(r) && r >= 0) {
              // Millimetres are the sensors' resolution; fewer digits, smaller
              // frames.
              ranges.push_back(std::round(static_cast<double>(r) * 1000.0) /
                               1000.0);
            } else {
              ranges.push_back(nullptr);
            }
          }
          d["ranges_m"] = std::move(ranges);
          if (!s.intensities.empty()) d["intensities"] = s.intensities;
        } else if constexpr (std::is_same_v<T, Imu>) {
          d = {{"angular_velocity_radps", p.angular_velocity_radps},
               {"linear_acceleration_mps2", p.linear_acceleration_mps2}};
          if (p.orientation_xyzw) d["orientation_xyzw"] = *p.orientation_xyzw;
        } else if constexpr (std::is_same_v<T, Heading>) {
          d = {{"yaw_rad", p.yaw_rad}};
        } else if constexpr (std::is_same_v<T, GpsFix>) {
          d = {{"status", static_cast<int>(p.status)},
               {"lat_deg", p.lat_deg},
               {"lon_deg", p.lon_deg},
               {"alt_m", p.alt_m},
               {"position_covariance_m2", p.position_covariance_m2},
               {"covariance_type", p.covariance_type}};
        } else if constexpr (std::is_same_v<T, GasReading>) {
          d = EncodeGasFields(p.sensor_id, p.gas, p.value, p.unit);
          if (!p.has_value) d.erase("value");
          if (!p.sensor_kind.empty()) d["sensor_kind"] = p.sensor_kind;
          if (p.raw) {
            Json raw{{"value", p.raw->value}, {"unit", p.raw->unit}};
            if (p.raw->temperature_c)
              raw["temperature_c"] = *p.raw->temperature_c;
            if (p.raw->humidity_pct) raw["humidity_pct"] = *p.raw->humidity_pct;
            if (p.raw->uptime_s) raw["uptime_s"] = *p.raw->uptime_s;
            d["raw"] = std::move(raw);
          }
          if (p.odometry_pose)
            d["odometry_pose"] = EncodeReportedPose(*p.odometry_pose);
        } else if constexpr (std::is_same_v<T, Warning>) {
          d = EncodeGasFields(p.sensor_id, p.gas, p.value, p.unit);
          d["level"] = p.level;
          d["threshold"] = p.threshold;
          d["x_m"] = p.x_m;
          d["y_m"] = p.y_m;
          d["z_m"] = p.z_m;
          if (p.lat_deg && p.lon_deg) {
            d["lat_deg"] = *p.lat_deg;
            d["lon_deg"] = *p.lon_deg;
          }
          if (p.odometry_pose)
            d["odometry_pose"] = EncodeReportedPose(*p.odometry_pose);
        } else if constexpr (std::is_same_v<T, CommandStateReport>) {
          d = {{"command_id", p.command_id},
               {"state", std::string(CommandStateName(p.state))}};
          if (!p.message.empty()) d["message"] = p.message;
          if (p.progress_pct) d["progress_pct"] = *p.progress_pct;
        } else if constexpr (std::is_same_v<T, StereoFrame>) {
          static constexpr const char* kEncodings[] = {"mono8", "png", "jpeg"};
          d = {{"camera_id", p.camera_id},
               {"calibration", p.calibration},
               {"encoding", kEncodings[static_cast<int>(p.encoding)]},
               {"width", p.width},
               {"height", p.height},
               {"left_bytes", p.left.size()},
               {"right_bytes", p.right.size()}};
          blob->append(p.left.begin(), p.left.end());
          blob->append(p.right.begin(), p.right.end());
        } else if constexpr (std::is_same_v<T, PointCloud>) {
          d = {{"sensor_id", p.sensor_id},
               {"frame", p.in_site_frame ? "site" : "base"},
               {"fields", p.has_intensity ? "xyzi" : "xyz"},
               {"points", p.points()}};
          if (p.width != 0 || p.height != 0) {
            d["width"] = p.width;
            d["height"] = p.height;
          }
          blob->append(reinterpret_cast<const char*>(p.values.data()),
                       p.values.size() * sizeof(float));
        }
      },
      payload);
  return d;
}

// The seq a frame carries, whatever else is wrong with it: an integer
// 0 .. 2^53-1 (an integral float counts, as the envelope reads it).
std::optional<uint64_t> ReadableSeq(const Json& root) {
  if (!root.is_object()) return std::nullopt;
  const auto it = root.find("seq");
  if (it == root.end() || !it->is_number()) return std::nullopt;
  const double v = it->get<double>();
  if (!std::isfinite(v) || v < 0 || v > kMaxSeq || v != std::floor(v))
    return std::nullopt;
  return it->is_number_unsigned() ? it->get<uint64_t>()
                                  : static_cast<uint64_t>(v);
}

// What 'root' says of itself, before anything is checked.
void ReadFacts(const Json& root, FrameFacts* facts) {
  if (facts == nullptr) return;
  *facts = FrameFacts{};
  if (!root.is_object()) return;
  facts->seq = ReadableSeq(root);
  if (auto t = root.find("type");
      t != root.end() && t->is_string() &&
      !t->get_ref<const std::string&>().empty() &&
      t->get_ref<const std::string&>().size() <= 32) {
    facts->type = t->get<std::string>();
  }
  if (auto r = root.find("robot"); r != root.end() && r->is_string() &&
                                   IsValidRobotId(r->get<std::string>()))
    facts->robot = r->get<std::string>();
  if (auto d = root.find("data"); d != root.end() && d->is_object()) {
    for (const char* key : {"sensor_id", "camera_id"}) {
      auto id = d->find(key);
      if (id != d->end() && id->is_string() &&
          !id->get_ref<const std::string&>().empty() &&
          id->get_ref<const std::string&>().size() <= 32) {
        facts->sensor_id = id->get<std::string>();
        break;
      }
    }
  }
}

// Reads and checks the envelope of 'root' into 'm.envelope' and returns the
// data object. 'marks': the frame went through MarkNonFinite.
Result<const Json*> DecodeEnvelope(const Json& root, RobotMessage& m,
                                   bool marks) {
  if (!root.is_object())
    return MakeError("bad_json", "message must be a JSON object");
  FieldReader env_reader(root, "", marks);
  auto& e = m.envelope;
  // The version first: a newer robot's envelope may differ in anything
  // else, and what it needs to hear is that this station speaks 1.
  const double version = env_reader.Number("v", 0, 1000);
  if (env_reader.ok() && version != kProtocolVersion) {
    return MakeError("unsupported_version",
                     "protocol version " +
                         std::to_string(static_cast<long>(version)) +
                         " is not supported; this station speaks " +
                         std::to_string(kProtocolVersion));
  }
  e.type = env_reader.String("type", 32);
  e.robot = env_reader.String("robot", 32);
  const double seq = env_reader.Number("seq", 0, kMaxSeq);
  const double stamp = env_reader.Number("stamp", 0, kMaxUnixSeconds);
  if (!env_reader.ok())
    return MakeError("bad_envelope", env_reader.error().message);
  if (!IsValidRobotId(e.robot)) {
    return MakeError("bad_envelope",
                     "field 'robot' must be 1..32 of [A-Za-z0-9_-]");
  }
  if (seq != std::floor(seq))
    return MakeError("bad_envelope", "field 'seq' must be an integer");
  e.version = static_cast<int>(version);
  e.seq = static_cast<uint64_t>(seq);
  e.stamp = FromUnixSeconds(stamp);
  if (e.stamp.time_since_epoch().count() <= 0)
    return MakeError("bad_envelope", "field 'stamp' must be > 0");
  auto data_it = root.find("data");
  if (data_it == root.end() || !data_it->is_object()) {
    return MakeError("bad_envelope", "field 'data' must be an object");
  }
  // One rule for seq (§ 2): 0 for the unsequenced types, 1 .. 2^53-1 for
  // the others. Checked here, before the payload, so that only a whole
  // envelope can decide a seq.
  if (const auto sequenced = IsSequencedType(e.type)) {
    if (!*sequenced && e.seq != 0) {
      return MakeError("bad_envelope", "field 'seq' must be 0 for " + e.type +
                                           " (it is not sequenced)");
    }
    if (*sequenced && e.seq == 0) {
      return MakeError("bad_envelope", "field 'seq' must be at least 1 for " +
                                           e.type + " (it is sequenced)");
    }
  }
  return &*data_it;
}

// NaN, Infinity (any case and sign) and number literals beyond a double's
// range are not JSON, but robots' JSON writers emit them (Python's json by
// default). Outside strings, each becomes a marked string, so that the
// decoder can refuse the field that carried it by name. nullopt when the
// text has none of them.
std::optional<std::string> MarkNonFinite(std::string_view text) {
  auto is_word = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '+' ||
           c == '-' || c == '.';
  };
  auto non_finite = [](std::string_view t) {
    std::string lower;
    for (char c : t)
      lower.push_back(
          static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    std::string_view w = lower;
    if (!w.empty() && (w[0] == '-' || w[0] == '+')) w.remove_prefix(1);
    if (w == "nan" || w == "inf" || w == "infinity") return true;
    // A JSON number (-?int frac? exp?) whose value overflows a double.
    std::size_t i = t[0] == '-' ? 1 : 0, digits = 0;
    while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])))
      i++, digits++;
    if (digits == 0) return false;
    if (i < t.size() && t[i] == '.') {
      i++;
      std::size_t frac = 0;
      while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])))
        i++, frac++;
      if (frac == 0) return false;
    }
    if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
      i++;
      if (i < t.size() && (t[i] == '+' || t[i] == '-')) i++;
      std::size_t exp = 0;
      while (i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])))
        i++, exp++;
      if (exp == 0) return false;
    }
    if (i != t.size()) return false;
    return std::isinf(std::strtod(std::string(t).c_str(), nullptr));
  };
  std::string out;
  bool changed = false;
  std::size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    if (c == '"') {
      std::size_t j = i + 1;
      while (j < text.size() && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
      j = std::min(j + 1, text.size());
      out.append(text.substr(i, j - i));
      i = j;
    } else if (is_word(c)) {
      std::size_t j = i;
      while (j < text.size() && is_word(text[j])) j++;
      const std::string_view word = text.substr(i, j - i);
      if (non_finite(word)) {
        out += "\"\\u0001";
        out.append(word);
        out += '"';
        changed = true;
      } else {
        out.append(word);
      }
      i = j;
    } else {
      out.push_back(c);
      i++;
    }
  }
  if (!changed) return std::nullopt;
  return out;
}

// The first marked number in 'root' (see MarkNonFinite), the shallowest
// first: its field's path ("data.values[2]"), what it was ("NaN"), and
// whether it stood where a key does (not JSON in any reading). Iterative:
// a frame may nest as deep as its size allows. O(values).
struct Mark {
  std::string path, text;
  bool in_key = false;
};
std::optional<Mark> FindMark(const Json& root, bool keys_only = false) {
  struct Node {
    const Json* json;
    std::size_t parent;  // Index in 'nodes'; the root's is itself.
    std::string step;    // "key", ".key" or "[3]".
  };
  std::vector<Node> nodes{{&root, 0, ""}};
  auto path_of = [&](std::size_t i) {
    std::vector<const std::string*> steps;
    for (; i != 0; i = nodes[i].parent) steps.push_back(&nodes[i].step);
    std::string path;
    for (auto it = steps.rbegin(); it != steps.rend(); ++it) path += **it;
    return path;
  };
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const Json& j = *nodes[i].json;
    if (!keys_only && IsNonFiniteMark(j)) {
      return Mark{path_of(i), j.get_ref<const std::string&>().substr(1)};
    }
    if (j.is_object()) {
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (!it.key().empty() && it.key()[0] == kNonFiniteMark)
          return Mark{path_of(i), it.key().substr(1), true};
        nodes.push_back({&*it, i, (i == 0 ? "" : ".") + it.key()});
      }
    } else if (j.is_array()) {
      for (std::size_t k = 0; k < j.size(); ++k)
        nodes.push_back({&j[k], i, "[" + std::to_string(k) + "]"});
    }
  }
  return std::nullopt;
}

// Parses 'text'; a text that is JSON but for non-finite numbers parses with
// them marked ('*marks' set).
Json ParseFrameJson(std::string_view text, bool* marks) {
  *marks = false;
  Json root = Json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!root.is_discarded()) return root;
  if (auto marked = MarkNonFinite(text)) {
    root = Json::parse(*marked, nullptr, false);
    *marks = !root.is_discarded();
  }
  return root;
}

Result<Payload> DecodeTextPayload(const std::string& type, FieldReader& r) {
  if (type == "hello") return DecodeHello(r);
  if (type == "heartbeat") return DecodeHeartbeat(r);
  if (type == "time_reply") return DecodeTimeReply(r);
  if (type == "status") return DecodeStatus(r);
  if (type == "odometry") return DecodeOdometry(r);
  if (type == "laser_scan") return DecodeLaserScan(r);
  if (type == "imu") return DecodeImu(r);
  if (type == "heading") return DecodeHeading(r);
  if (type == "gps") return DecodeGps(r);
  if (type == "gas") return DecodeGas(r);
  if (type == "warning") return DecodeWarning(r);
  if (type == "command_state") return DecodeCommandState(r);
  if (IsBinaryType(type)) {
    return MakeError("unknown_type",
                     "'" + type + "' travels in a binary frame");
  }
  return MakeError("unknown_type", "unknown message type '" + type + "'");
}

Result<RobotMessage> Finish(RobotMessage m, Result<Payload> payload,
                            const Json& root, bool marks, FrameFacts* facts) {
  if (!payload) return Unexpected{payload.error()};
  m.payload = std::move(payload.value());
  if (marks) {
    // A non-finite number the payload's fields did not reach (an unknown
    // field): still not JSON, still refused by name. One where a key
    // stands is no JSON at all.
    if (auto mark = FindMark(root)) {
      if (mark->in_key) {
        if (facts != nullptr) facts->decides_seq = false;
        return MakeError("bad_json", "message is not valid JSON (" +
                                         mark->text + " as a key)");
      }
      const bool in_data = mark->path.rfind("data.", 0) == 0 ||
                           mark->path.rfind("data[", 0) == 0;
      if (!in_data && facts != nullptr) facts->decides_seq = false;
      return MakeError(in_data ? "bad_field" : "bad_envelope",
                       "field '" + mark->path +
                           "' must be a finite number, not " + mark->text);
    }
  }
  if (auto* scan = std::get_if<LaserScanMessage>(&m.payload))
    scan->scan.stamp = m.envelope.stamp;
  return m;
}

// --- Commands ---

Result<CommandArgs> DecodeArgs(const std::string& command, const Json& args) {
  if (!args.is_object())
    return MakeError("bad_field", "field 'args' must be an object");
  FieldReader r(args, "args.");
  if (command == "go_to_pose") {
    GoToPose g;
    g.x_m = r.Number("x_m", -kMaxExtentM, kMaxExtentM);
    g.y_m = r.Number("y_m", -kMaxExtentM, kMaxExtentM);
    g.yaw_rad = r.OptionalNumber("yaw_rad", -4 * M_PI, 4 * M_PI);
    if (!r.ok()) return Unexpected{r.error()};
    return CommandArgs{g};
  }
  if (command == "follow_path") {
    FollowPath f;
    const Json* path = r.Find("path", true);
    if (path != nullptr) {
      if (!path->is_array() || path->empty() || path->size() > kMaxPathPoints) {
        r.Fail("path", "must be an array of 1.." +
                           std::to_string(kMaxPathPoints) + " points");
      } else {
        for (const Json& p : *path) {
          if (!p.is_array() || p.size() != 2 || !p[0].is_number() ||
              !p[1].is_number() || !std::isfinite(p[0].get<double>()) ||
              !std::isfinite(p[1].get<double>()) ||
              std::abs(p[0].get<double>()) > kMaxExtentM ||
              std::abs(p[1].get<double>()) > kMaxExtentM) {
            r.Fail("path", "points must be [x_m, y_m] within 100 km");
            break;
          }
          f.path_m.push_back({p[0].get<double>(), p[1].get<double>()});
        }
      }
    }
    const std::string frame = r.String("frame", 16, false);
    if (r.ok() && !frame.empty() && frame != "site" && frame != "odometry") {
      r.Fail("frame", "must be \"site\" or \"odometry\"");
    }
    f.odometry_frame = frame == "odometry";
    if (!r.ok()) return Unexpected{r.error()};
    return CommandArgs{std::move(f)};
  }
  if (command == "stop") return CommandArgs{Stop{}};
  if (command == "return_home") return CommandArgs{ReturnHome{}};
  if (command == "explore") {
    Explore e;
    if (const Json* b = r.Find("bounds", false)) {
      if (!b->is_object()) {
        r.Fail("bounds", "must be an object");
      } else {
        FieldReader br(*b, "args.bounds.");
        Bounds bounds{br.Number("min_x_m", -kMaxExtentM, kMaxExtentM),
                      br.Number("min_y_m", -kMaxExtentM, kMaxExtentM),
                      br.Number("max_x_m", -kMaxExtentM, kMaxExtentM),
                      br.Number("max_y_m", -kMaxExtentM, kMaxExtentM)};
        if (br.ok() && (bounds.max_x_m <= bounds.min_x_m ||
                        bounds.max_y_m <= bounds.min_y_m)) {
          br.Fail("max_x_m", "and max_y_m must exceed the minimums");
        }
        if (!br.ok()) return Unexpected{br.error()};
        e.bounds = bounds;
      }
    }
    if (!r.ok()) return Unexpected{r.error()};
    return CommandArgs{e};
  }
  if (command == "set_thresholds") {
    SetThresholds s;
    const Json* list = r.Find("thresholds", true);
    if (list != nullptr &&
        (!list->is_array() || list->empty() || list->size() > 16)) {
      r.Fail("thresholds", "must be an array of 1..16 entries");
    } else if (list != nullptr) {
      for (std::size_t i = 0; i < list->size(); ++i) {
        const Json& t = (*list)[i];
        if (!t.is_object()) {
          r.Fail("thresholds", "entries must be objects");
          break;
        }
        FieldReader tr(t, "args.thresholds[" + std::to_string(i) + "].");
        ThresholdSetting ts;
        ts.gas = tr.String("gas", 16);
        ts.unit = tr.Enum("unit", {"ppm", "ppb", "%vol", "%LEL"});
        ts.a1 = tr.Number("a1", 0, 1e6);
        ts.a2 = tr.Number("a2", 0, 1e6);
        ts.idlh = tr.OptionalNumber("idlh", 0, 1e6);
        if (tr.ok() && !IsToken(ts.gas, 16))
          tr.Fail("gas", "must be a chemical formula like \"CH4\"");
        if (!tr.ok()) return Unexpected{tr.error()};
        s.thresholds.push_back(std::move(ts));
      }
    }
    if (!r.ok()) return Unexpected{r.error()};
    return CommandArgs{std::move(s)};
  }
  return MakeError("bad_command", "unknown command '" + command + "'");
}

Json ArgsJson(const CommandArgs& args) {
  Json j = Json::object();
  std::visit(
      [&](const auto& a) {
        using T = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<T, GoToPose>) {
          j = {{"x_m", a.x_m}, {"y_m", a.y_m}};
          if (a.yaw_rad) j["yaw_rad"] = *a.yaw_rad;
        } else if constexpr (std::is_same_v<T, FollowPath>) {
          j["path"] = a.path_m;
          if (a.odometry_frame) j["frame"] = "odometry";
        } else if constexpr (std::is_same_v<T, Explore>) {
          if (a.bounds) {
            j["bounds"] = {{"min_x_m", a.bounds->min_x_m},
                           {"min_y_m", a.bounds->min_y_m},
                           {"max_x_m", a.bounds->max_x_m},
                           {"max_y_m", a.bounds->max_y_m}};
          }
        } else if constexpr (std::is_same_v<T, SetThresholds>) {
          j["thresholds"] = Json::array();
          for (const auto& t : a.thresholds) {
            Json jt = {
                {"gas", t.gas}, {"unit", t.unit}, {"a1", t.a1}, {"a2", t.a2}};
            if (t.idlh) jt["idlh"] = *t.idlh;
            j["thresholds"].push_back(jt);
          }
        }
      },
      args);
  return j;
}

std::string Dump(const Json& j) {
  // Robot software may hand us non-UTF-8 text; never throw over it.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace

bool IsValidRobotId(std::string_view id) {
  if (id.empty() || id.size() > 32) return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

std::string_view TypeName(const Payload& payload) {
  static_assert(std::size(kTypeNames) == std::variant_size_v<Payload>);
  return kTypeNames[payload.index()];
}

std::string_view RobotModeName(RobotMode mode) {
  static constexpr std::string_view kNames[] = {
      "idle",    "manual",         "autonomous", "returning",
      "stopped", "emergency_stop", "fault"};
  return kNames[static_cast<int>(mode)];
}

std::string_view CommandName(const CommandArgs& args) {
  static constexpr std::string_view kNames[] = {"go_to_pose", "follow_path",
                                                "stop",       "return_home",
                                                "explore",    "set_thresholds"};
  static_assert(std::size(kNames) == std::variant_size_v<CommandArgs>);
  return kNames[args.index()];
}

bool IsBinary(const Payload& payload) {
  return std::holds_alternative<StereoFrame>(payload) ||
         std::holds_alternative<PointCloud>(payload);
}

bool IsReliable(const Payload& payload) {
  return std::holds_alternative<GasReading>(payload) ||
         std::holds_alternative<Warning>(payload) ||
         std::holds_alternative<CommandStateReport>(payload);
}

bool IsSequenced(const Payload& payload) {
  static_assert(
      std::is_same_v<std::variant_alternative_t<kUnsequencedTypes - 1, Payload>,
                     TimeReply> &&
      std::is_same_v<std::variant_alternative_t<kUnsequencedTypes, Payload>,
                     RobotStatus>);
  return payload.index() >= kUnsequencedTypes;
}

std::string BulkKey(const Payload& payload) {
  std::string key(TypeName(payload));
  if (const auto* s = std::get_if<LaserScanMessage>(&payload)) {
    key += "/" + s->sensor_id;
  } else if (const auto* f = std::get_if<StereoFrame>(&payload)) {
    key += "/" + f->camera_id;
  } else if (const auto* c = std::get_if<PointCloud>(&payload)) {
    key += "/" + c->sensor_id;
  }
  return key;
}

Result<RobotMessage> Decode(std::string_view text, FrameFacts* facts) {
  if (facts != nullptr) *facts = FrameFacts{};
  if (text.size() > kMaxMessageBytes) {
    return MakeError("too_large", "message of " + std::to_string(text.size()) +
                                      " bytes exceeds " +
                                      std::to_string(kMaxMessageBytes));
  }
  bool marks = false;
  const Json root = ParseFrameJson(text, &marks);
  if (root.is_discarded() || (marks && FindMark(root, /*keys_only=*/true)))
    return MakeError("bad_json", "message is not valid JSON");
  ReadFacts(root, facts);
  RobotMessage m;
  auto data = DecodeEnvelope(root, m, marks);
  if (!data) return Unexpected{data.error()};
  if (facts != nullptr && !IsBinaryType(m.envelope.type))
    facts->decides_seq = IsSequencedType(m.envelope.type).value_or(false);
  FieldReader r(**data, "data.", marks);
  Result<Payload> payload = DecodeTextPayload(m.envelope.type, r);
  return Finish(std::move(m), std::move(payload), root, marks, facts);
}

Result<RobotMessage> DecodeBinary(std::string_view bytes, FrameFacts* facts) {
  if (facts != nullptr) *facts = FrameFacts{};
  if (bytes.size() > kMaxBinaryFrameBytes) {
    return MakeError("too_large", "binary frame of " +
                                      std::to_string(bytes.size()) +
                                      " bytes exceeds " +
                                      std::to_string(kMaxBinaryFrameBytes));
  }
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kBinaryMagic, 4) != 0)
    return MakeError("bad_binary", "binary frame must start with \"CNRY\"");
  const auto* u = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t header_len = std::size_t{u[4]} | (std::size_t{u[5]} << 8) |
                                 (std::size_t{u[6]} << 16) |
                                 (std::size_t{u[7]} << 24);
  if (header_len < 2 || header_len > kMaxBinaryHeaderBytes ||
      header_len > bytes.size() - 8) {
    return MakeError("bad_binary",
                     "header length " + std::to_string(header_len) +
                         " is outside 2..65536 or beyond the frame");
  }
  bool marks = false;
  const Json root = ParseFrameJson(bytes.substr(8, header_len), &marks);
  if (root.is_discarded() || (marks && FindMark(root, /*keys_only=*/true)))
    return MakeError("bad_binary", "binary frame header is not valid JSON");
  ReadFacts(root, facts);
  RobotMessage m;
  auto data = DecodeEnvelope(root, m, marks);
  if (!data) return Unexpected{data.error()};
  const std::string& type = m.envelope.type;
  if (facts != nullptr) facts->decides_seq = IsBinaryType(type);
  FieldReader r(**data, "data.", marks);
  const std::string_view blob = bytes.substr(8 + header_len);
  Result<Payload> payload =
      type == "stereo_frame" ? DecodeStereoFrame(r, blob)
      : type == "point_cloud"
          ? DecodePointCloud(r, blob)
          : Result<Payload>(MakeError(
                "unknown_type", "'" + type + "' is not a binary message type"));
  return Finish(std::move(m), std::move(payload), root, marks, facts);
}

bool IsKnownSensorType(std::string_view type) {
  return std::find(std::begin(kKnownSensorTypes), std::end(kKnownSensorTypes),
                   type) != std::end(kKnownSensorTypes);
}

std::optional<bool> IsSequencedType(std::string_view type) {
  const auto it = std::find(std::begin(kTypeNames), std::end(kTypeNames), type);
  if (it == std::end(kTypeNames)) return std::nullopt;
  return it - std::begin(kTypeNames) >=
         static_cast<std::ptrdiff_t>(kUnsequencedTypes);
}

std::string Encode(const RobotMessage& message) {
  const auto& e = message.envelope;
  std::string blob;
  Json root = {{"v", e.version},
               {"type", std::string(TypeName(message.payload))},
               {"robot", e.robot},
               {"seq", e.seq},
               {"stamp", ToUnixSeconds(e.stamp)},
               {"data", EncodePayload(message.payload, &blob)}};
  if (!IsBinary(message.payload)) return Dump(root);
  const std::string header = Dump(root);
  std::string out(kBinaryMagic, 4);
  const auto n = static_cast<uint32_t>(header.size());
  for (int i = 0; i < 4; ++i)
    out.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
  out += header;
  out += blob;
  return out;
}

std::string EncodeWelcome(const Welcome& w) {
  return Dump({{"v", kProtocolVersion},
               {"type", "welcome"},
               {"station", "canary"},
               {"version", w.version},
               {"protocol", kProtocolVersion},
               {"robot", w.robot},
               {"last_seq", w.last_seq},
               {"server_time", ToUnixSeconds(w.server_time)}});
}

std::string EncodeError(const Error& error, std::optional<uint64_t> seq) {
  Json j = {{"v", kProtocolVersion},
            {"type", "error"},
            {"code", error.code},
            {"message", error.message}};
  j["seq"] = seq ? Json(*seq) : Json(nullptr);
  return Dump(j);
}

std::string EncodeAck(uint64_t seq) {
  return Dump({{"v", kProtocolVersion}, {"type", "ack"}, {"seq", seq}});
}

std::string EncodeTimeSync(double t1_s) {
  return Dump({{"v", kProtocolVersion}, {"type", "time_sync"}, {"t1", t1_s}});
}

std::string EncodeCommand(const Command& c) {
  return Dump({{"v", kProtocolVersion},
               {"type", "command"},
               {"command_id", c.command_id},
               {"command", std::string(CommandName(c.args))},
               {"args", ArgsJson(c.args)},
               {"issued", ToUnixSeconds(c.issued)}});
}

std::string EncodeCommandArgs(const CommandArgs& args) {
  return Dump(ArgsJson(args));
}

Result<CommandArgs> DecodeCommandArgs(std::string_view command,
                                      std::string_view args_json) {
  const Json args = Json::parse(args_json, nullptr, false);
  if (args.is_discarded())
    return MakeError("bad_json", "args are not valid JSON");
  return DecodeArgs(std::string(command), args);
}

Result<StationFrame> DecodeStationFrame(std::string_view text) {
  const Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return MakeError("bad_json", "station frame is not a JSON object");
  FieldReader r(j, "");
  const int64_t version = r.Integer("v", 0, 1000);
  const std::string type = r.String("type", 32);
  if (!r.ok()) return MakeError("bad_envelope", r.error().message);
  if (version != kProtocolVersion) {
    return MakeError("unsupported_version",
                     "station speaks protocol " + std::to_string(version));
  }
  constexpr double kMaxSeq = 9007199254740991.0;
  if (type == "ack") {
    const int64_t seq = r.Integer("seq", 0, static_cast<int64_t>(kMaxSeq));
    if (!r.ok()) return Unexpected{r.error()};
    return StationFrame{Ack{static_cast<uint64_t>(seq)}};
  }
  if (type == "welcome") {
    Welcome w;
    w.version = r.String("version", 64);
    w.robot = r.String("robot", 32);
    w.last_seq = static_cast<uint64_t>(
        r.Integer("last_seq", 0, static_cast<int64_t>(kMaxSeq)));
    w.server_time = FromUnixSeconds(r.Number("server_time", 0, 4102444800.0));
    if (!r.ok()) return Unexpected{r.error()};
    return StationFrame{std::move(w)};
  }
  if (type == "error") {
    ErrorFrame e;
    e.error.code = r.String("code", 64);
    e.error.message = r.String("message", 4096, false);
    if (r.Find("seq", false) != nullptr) {
      e.seq = static_cast<uint64_t>(
          r.Integer("seq", 0, static_cast<int64_t>(kMaxSeq)));
    }
    if (!r.ok()) return Unexpected{r.error()};
    return StationFrame{std::move(e)};
  }
  if (type == "time_sync") {
    TimeSync t{r.Number("t1", 0, 4102444800.0)};
    if (!r.ok()) return Unexpected{r.error()};
    return StationFrame{t};
  }
  if (type == "command") {
    Command c;
    c.command_id = r.String("command_id", 64);
    const std::string command = r.String("command", 32);
    c.issued = FromUnixSeconds(r.Number("issued", 0, 4102444800.0, 0.0));
    const Json* args = r.Find("args", false);
    if (!r.ok()) return Unexpected{r.error()};
    auto decoded = DecodeArgs(command, args ? *args : Json::object());
    if (!decoded) return Unexpected{decoded.error()};
    c.args = std::move(decoded.value());
    return StationFrame{std::move(c)};
  }
  return MakeError("unknown_type", "unknown station frame '" + type + "'");
}

}  // namespace canary::robot_link
