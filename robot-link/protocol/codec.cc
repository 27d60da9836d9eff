#include "robot-link/protocol/codec.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

namespace canary::robot_link {
namespace {

using Json = nlohmann::json;

// Reads fields of one JSON object; the first failure is kept and later reads
// become no-ops, so decoders read top to bottom and check once.
class FieldReader {
 public:
  FieldReader(const Json& object, std::string prefix)
      : object_(object), prefix_(std::move(prefix)) {}

  bool ok() const { return !error_; }
  const Error& error() const { return *error_; }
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
      Fail(name, "must be a number");
      return 0;
    }
    const double v = j->get<double>();
    if (!std::isfinite(v)) {
      Fail(name, "must be finite");
    } else if (v < min || v > max) {
      Fail(name, "out of range [" + Num(min) + ", " + Num(max) + "]");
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

 private:
  static std::string Num(double v) {
    Json j = v;
    return j.dump();
  }
  const Json& object_;
  std::string prefix_;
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

Result<Payload> DecodeHello(FieldReader& r) {
  const std::string kind = r.String("kind", 8);
  Hello hello;
  if (kind == "ugv") {
    hello.kind = RobotKind::kUgv;
  } else if (kind == "uav") {
    hello.kind = RobotKind::kUav;
  } else if (r.ok()) {
    r.Fail("kind", "must be \"ugv\" or \"uav\"");
  }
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
        FieldReader sr(s, "data.sensors[" + std::to_string(i) + "].");
        SensorInfo info{sr.String("id", 32), sr.String("type", 16),
                        sr.String("gas", 16, false),
                        sr.String("unit", 8, false)};
        if (!sr.ok()) return Unexpected{sr.error()};
        hello.sensors.push_back(std::move(info));
      }
    }
  }
  hello.boot_id = r.String("boot_id", 64, false);
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(hello)};
}

Result<Payload> DecodeOdometry(FieldReader& r) {
  constexpr double kMaxExtentM = 1e5;  // 100 km: beyond any site.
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
                                   std::min(expected, 1e12))));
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

Result<Payload> DecodeGas(FieldReader& r) {
  GasReading g;
  g.sensor_id = r.String("sensor_id", 32);
  g.gas = r.String("gas", 16);
  g.value = r.Number("value", 0, 1e6);
  g.unit = r.String("unit", 8);
  g.sensor_kind = r.String("sensor_kind", 24, false);
  if (r.ok() && !IsToken(g.gas, 16))
    r.Fail("gas", "must be a chemical formula like \"CH4\"");
  if (r.ok() && g.unit != "ppm" && g.unit != "ppb" && g.unit != "%vol" &&
      g.unit != "%LEL") {
    r.Fail("unit", "must be one of ppm, ppb, %vol, %LEL");
  }
  if (r.ok() && g.unit == "%vol" && g.value > 100)
    r.Fail("value", "exceeds 100 %vol");
  if (r.ok() && g.unit == "%LEL" && g.value > 100)
    r.Fail("value", "exceeds 100 %LEL");
  if (!r.ok()) return Unexpected{r.error()};
  return Payload{std::move(g)};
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
  f.covariance_type = static_cast<int>(r.Number("covariance_type", 0, 3, 0.0));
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

Json EncodePayload(const Payload& payload) {
  Json d = Json::object();
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, Hello>) {
          d["kind"] = p.kind == RobotKind::kUav ? "uav" : "ugv";
          if (!p.boot_id.empty()) d["boot_id"] = p.boot_id;
          d["sensors"] = Json::array();
          for (const auto& s : p.sensors) {
            Json js = {{"id", s.id}, {"type", s.type}};
            if (!s.gas.empty()) js["gas"] = s.gas;
            if (!s.unit.empty()) js["unit"] = s.unit;
            d["sensors"].push_back(js);
          }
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
            if (std::isfinite(r)) {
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
        } else if constexpr (std::is_same_v<T, GasReading>) {
          d = {{"sensor_id", p.sensor_id},
               {"gas", p.gas},
               {"value", p.value},
               {"unit", p.unit}};
          if (!p.sensor_kind.empty()) d["sensor_kind"] = p.sensor_kind;
        } else if constexpr (std::is_same_v<T, GpsFix>) {
          d = {{"status", static_cast<int>(p.status)},
               {"lat_deg", p.lat_deg},
               {"lon_deg", p.lon_deg},
               {"alt_m", p.alt_m},
               {"position_covariance_m2", p.position_covariance_m2},
               {"covariance_type", p.covariance_type}};
        } else if constexpr (std::is_same_v<T, Heading>) {
          d = {{"yaw_rad", p.yaw_rad}};
        }
      },
      payload);
  return d;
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
  static constexpr std::string_view kNames[] = {
      "hello", "odometry", "laser_scan", "gas", "gps", "heading"};
  return kNames[payload.index()];
}

Result<RobotMessage> Decode(std::string_view text, Envelope* envelope_out) {
  if (text.size() > kMaxMessageBytes) {
    return MakeError("too_large", "message of " + std::to_string(text.size()) +
                                      " bytes exceeds " +
                                      std::to_string(kMaxMessageBytes));
  }
  const Json root = Json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (root.is_discarded())
    return MakeError("bad_json", "message is not valid JSON");
  if (!root.is_object())
    return MakeError("bad_json", "message must be a JSON object");

  FieldReader env_reader(root, "");
  RobotMessage m;
  auto& e = m.envelope;
  const double version = env_reader.Number("v", 0, 1000);
  e.type = env_reader.String("type", 32);
  e.robot = env_reader.String("robot", 32);
  const double seq =
      env_reader.Number("seq", 0, 9007199254740991.0);  // 2^53 - 1.
  const double stamp = env_reader.Number(
      "stamp", 0, 4102444800.0);  // Before 2100 (fits int64 ns).
  if (!env_reader.ok())
    return MakeError("bad_envelope", env_reader.error().message);
  if (version != kProtocolVersion) {
    return MakeError("unsupported_version",
                     "protocol version " +
                         std::to_string(static_cast<long>(version)) +
                         " is not supported; this station speaks " +
                         std::to_string(kProtocolVersion));
  }
  if (!IsValidRobotId(e.robot)) {
    return MakeError("bad_envelope",
                     "field 'robot' must be 1..32 of [A-Za-z0-9_-]");
  }
  if (seq != std::floor(seq))
    return MakeError("bad_envelope", "field 'seq' must be an integer");
  e.version = static_cast<int>(version);
  e.seq = static_cast<uint64_t>(seq);
  e.stamp = FromUnixSeconds(stamp);
  if (envelope_out != nullptr) *envelope_out = e;

  auto data_it = root.find("data");
  if (data_it == root.end() || !data_it->is_object()) {
    return MakeError("bad_envelope", "field 'data' must be an object");
  }
  const Json& data = *data_it;
  FieldReader r(data, "data.");
  Result<Payload> payload =
      MakeError("unknown_type", "unknown message type '" + e.type + "'");
  if (e.type == "hello") {
    payload = DecodeHello(r);
  } else if (e.type == "odometry") {
    payload = DecodeOdometry(r);
  } else if (e.type == "laser_scan") {
    payload = DecodeLaserScan(r);
  } else if (e.type == "gas") {
    payload = DecodeGas(r);
  } else if (e.type == "gps") {
    payload = DecodeGps(r);
  } else if (e.type == "heading") {
    payload = DecodeHeading(r);
  }
  if (!payload) return Unexpected{payload.error()};
  m.payload = std::move(payload.value());
  if (auto* scan = std::get_if<LaserScanMessage>(&m.payload))
    scan->scan.stamp = e.stamp;
  return m;
}

std::string Encode(const RobotMessage& message) {
  const auto& e = message.envelope;
  Json root = {{"v", e.version},
               {"type", std::string(TypeName(message.payload))},
               {"robot", e.robot},
               {"seq", e.seq},
               {"stamp", ToUnixSeconds(e.stamp)},
               {"data", EncodePayload(message.payload)}};
  // Robot software may hand us non-UTF-8 ids; never throw over it.
  return root.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string EncodeAck(uint64_t seq) {
  return Json{{"v", kProtocolVersion}, {"type", "ack"}, {"seq", seq}}.dump();
}

std::optional<uint64_t> DecodeAck(std::string_view frame) {
  if (frame.find("\"ack\"") == std::string_view::npos) return std::nullopt;
  const Json j = Json::parse(frame, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("type", "") != "ack") {
    return std::nullopt;
  }
  auto seq = j.find("seq");
  if (seq == j.end() || !seq->is_number_unsigned()) return std::nullopt;
  return seq->get<uint64_t>();
}

bool IsReliable(const Payload& payload) {
  return std::holds_alternative<GasReading>(payload);
}

std::string EncodeWelcome(std::string_view station_version) {
  return Json{{"v", kProtocolVersion},
              {"type", "welcome"},
              {"station", "canary"},
              {"version", std::string(station_version)}}
      .dump();
}

std::string EncodeError(const Error& error, std::optional<uint64_t> seq) {
  Json j = {{"v", kProtocolVersion},
            {"type", "error"},
            {"code", error.code},
            {"message", error.message}};
  j["seq"] = seq ? Json(*seq) : Json(nullptr);
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace canary::robot_link
