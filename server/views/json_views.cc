#include "server/views/json_views.h"

#include <cmath>

#include "common/geo/mgrs.h"
#include "common/rounding.h"
#include "mapping/gas/sensor_health.h"
#include "robot-link/protocol/codec.h"

namespace canary::server {

using Json = nlohmann::json;

namespace {
// Positions to millimetres, angles to milliradians: enough for operators,
// and it keeps frames small.
double Round(double v, double scale) { return std::round(v * scale) / scale; }

Json Iso(double t_s) { return FormatIso8601(FromUnixSeconds(t_s)); }

// A bump test or calibration event as the sensor panel shows it.
Json PanelEventJson(const storage::SensorEventRecord& e) {
  Json j{{"id", e.id},
         {"at", FormatIso8601(e.time)},
         {"passed", e.passed},
         {"by", e.by}};
  if (e.type == "bump") {
    j["gas"] = e.gas;
    j["applied"] = e.applied_concentration;
    j["response"] = e.response;
    j["tolerance_pct"] = e.tolerance_pct;
    j["time_to_alarm_s"] = e.time_to_alarm_s;
  }
  if (!e.note.empty()) j["note"] = e.note;
  return j;
}
}  // namespace

std::string Dump(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

Json RobotJson(const RobotView& r) {
  Json j = {{"id", r.id},
            {"kind", robot_link::RobotKindName(r.kind)},
            {"connected", r.connected},
            {"last_seen", FormatIso8601(r.last_seen)}};
  if (r.pose) {
    j["pose"] = {{"x_m", Round(r.pose->x_m, 1000)},
                 {"y_m", Round(r.pose->y_m, 1000)},
                 {"z_m", Round(r.pose->z_m, 1000)},
                 {"yaw_rad", Round(r.pose->yaw_rad, 1000)}};
  } else {
    j["pose"] = nullptr;
  }
  Json gas = Json::object();
  for (const auto& [name, g] : r.gas) {
    gas[name] = {{"value", g.value},
                 {"unit", g.unit},
                 {"stamp", FormatIso8601(g.stamp)},
                 {"sensor_flags", g.flags}};
  }
  j["gas"] = std::move(gas);
  if (r.gps && r.gps->status != robot_link::GpsStatus::kNoFix) {
    j["gps"] = {{"lat_deg", r.gps->lat_deg},
                {"lon_deg", r.gps->lon_deg},
                {"alt_m", r.gps->alt_m},
                {"status", "fix"}};
  } else {
    j["gps"] = nullptr;
  }
  j["heading_rad"] =
      r.heading_rad ? Json(Round(*r.heading_rad, 1000)) : Json(nullptr);
  if (r.status) {
    Json st = {{"battery_pct", Round(r.status->battery_pct, 10)},
               {"mode", std::string(robot_link::RobotModeName(r.status->mode))},
               {"faults", r.status->faults}};
    st["battery_v"] =
        r.status->battery_v ? Json(*r.status->battery_v) : Json(nullptr);
    st["link_quality_pct"] = r.status->link_quality_pct
                                 ? Json(Round(*r.status->link_quality_pct, 10))
                                 : Json(nullptr);
    j["status"] = std::move(st);
  } else {
    j["status"] = nullptr;
  }
  if (r.slam) {
    j["slam"] = {{"particles", r.slam->particles},
                 {"processed_scans", r.slam->processed_scans},
                 {"resamplings", r.slam->resamplings},
                 {"neff", Round(r.slam->neff, 10)},
                 {"correction_m", Round(r.slam->correction_m, 1000)},
                 {"correction_rad", Round(r.slam->correction_rad, 1000)}};
  } else {
    j["slam"] = nullptr;
  }
  if (r.imu) {
    j["imu"] = {{"angular_velocity_radps", r.imu->angular_velocity_radps},
                {"linear_acceleration_mps2", r.imu->linear_acceleration_mps2}};
  } else {
    j["imu"] = nullptr;
  }
  j["clock_offset_s"] =
      r.clock_offset_s ? Json(Round(*r.clock_offset_s, 1e4)) : Json(nullptr);
  j["rtt_s"] = r.rtt_s ? Json(Round(*r.rtt_s, 1e4)) : Json(nullptr);
  j["clock_rate"] = Round(r.clock_rate, 1e6);
  j["stereo_frames"] = r.stereo_frames;
  j["point_clouds"] = r.point_clouds;
  j["bulk_bytes"] = r.bulk_bytes;
  j["warnings"] = r.warnings;
  Json declared = Json::array();
  for (const auto& s : r.declared_sensors) {
    Json d = {{"id", s.id},
              {"type", s.type},
              {"supported", robot_link::IsKnownSensorType(s.type)}};
    if (!s.gas.empty()) d["gas"] = s.gas;
    if (!s.unit.empty()) d["unit"] = s.unit;
    if (!s.sensor_kind.empty()) d["sensor_kind"] = s.sensor_kind;
    if (s.onboard_calibration) {
      const auto& oc = *s.onboard_calibration;
      Json c = {{"calibrated_at", nullptr}, {"bump_tested_at", nullptr}};
      if (oc.calibrated_at_s)
        c["calibrated_at"] =
            FormatIso8601(FromUnixSeconds(*oc.calibrated_at_s));
      if (oc.bump_tested_at_s) {
        c["bump_tested_at"] =
            FormatIso8601(FromUnixSeconds(*oc.bump_tested_at_s));
        c["bump_passed"] = oc.bump_passed;
      }
      d["onboard_calibration"] = std::move(c);
    }
    declared.push_back(std::move(d));
  }
  j["declared_sensors"] = std::move(declared);
  j["messages_accepted"] = r.messages_accepted;
  j["duplicates"] = r.duplicates;
  uint64_t rejected = 0;
  Json by_code = Json::object();
  for (const auto& [code, n] : r.rejected_by_code) {
    by_code[code] = n;
    rejected += n;
  }
  j["messages_rejected"] = rejected;
  j["rejected_by_code"] = std::move(by_code);
  return j;
}

Json RobotJson(const RobotView& robot,
               const std::vector<SensorPanel>& sensors) {
  Json j = RobotJson(robot);
  j["sensors"] = SensorPanelsJson(sensors);
  return j;
}

Json AlarmJson(const storage::AlarmRecord& a) {
  // Unknown positions are null, never 0: an alarm whose reading the
  // station could not place (docs/robot-link.md § 3.10).
  auto known = [](bool k, double v, double scale) {
    return k ? Json(Round(v, scale)) : Json(nullptr);
  };
  const bool p = a.position_known, peak = a.peak_position_known;
  std::string mgrs;
  if (p) {
    // Stored since schema v5; older alarms get theirs computed.
    mgrs = a.mgrs.empty() ? geo::ToMgrs(a.lat_deg, a.lon_deg).value_or("")
                          : a.mgrs;
  }
  Json j = {{"id", a.id},
            {"time", FormatIso8601(a.time)},
            {"received", FormatIso8601(a.received)},
            {"robot", a.robot},
            {"boot_id", a.boot_id},
            {"seq", a.seq},
            {"sensor_id", a.sensor_id},
            {"gas", a.gas},
            {"value", a.value},
            {"unit", a.unit},
            {"level", a.level},
            {"threshold", a.threshold},
            {"position_known", p},
            {"x_m", known(p, a.x_m, 1000)},
            {"y_m", known(p, a.y_m, 1000)},
            {"z_m", known(p, a.z_m, 1000)},
            {"lat_deg", known(p, a.lat_deg, 1e8)},
            {"lon_deg", known(p, a.lon_deg, 1e8)},
            {"alt_m", known(p, a.alt_m, 1000)},
            {"mgrs", p ? Json(mgrs) : Json(nullptr)},
            {"georef", a.georef},
            {"source", a.source},
            {"robot_time", FormatIso8601(a.robot_time)},
            {"condition", a.condition},
            {"state", storage::AlarmStateName(a.state)},
            {"peak_value", a.peak_value},
            {"peak_x_m", known(peak, a.peak_x_m, 1000)},
            {"peak_y_m", known(peak, a.peak_y_m, 1000)},
            {"peak_z_m", known(peak, a.peak_z_m, 1000)},
            {"peak_time", FormatIso8601(a.peak_time)},
            {"cleared_at", a.state == storage::AlarmState::kCleared
                               ? Json(FormatIso8601(a.cleared))
                               : Json(nullptr)},
            {"acked_by", a.acked_by.empty() ? Json(nullptr) : Json(a.acked_by)},
            {"acked_at",
             a.acked_by.empty() ? Json(nullptr) : Json(FormatIso8601(a.acked))},
            // Flagged, not hidden: the sensor was overdue, failed its bump
            // test, warming up or out of range when it measured this.
            {"sensor_flags", a.sensor_flags},
            {"sensor_trusted", mapping::FlagsTrusted(a.sensor_flags)},
            {"calibration_id", a.calibration_id}};
  return j;
}

Json CommandJson(const storage::CommandRecord& c) {
  Json args = Json::parse(c.args_json, nullptr, false);
  if (args.is_discarded()) args = Json::object();
  return {
      {"id", c.id},
      {"robot", c.robot},
      {"command", c.command},
      {"args", std::move(args)},
      {"state", CommandStateName(c.state)},
      {"message", c.message},
      {"progress_pct", c.progress_pct ? Json(*c.progress_pct) : Json(nullptr)},
      {"created", FormatIso8601(c.created)},
      {"updated", FormatIso8601(c.updated)},
      {"issued_by", c.issued_by}};
}

Json UserJson(const storage::UserRecord& u, Time now) {
  return {{"name", u.name},
          {"role", u.role},
          {"disabled", u.disabled},
          {"locked", u.locked_until > now},
          {"locked_until", u.locked_until > now
                               ? Json(FormatIso8601(u.locked_until))
                               : Json(nullptr)},
          {"failed_logins", u.failed_logins},
          {"created", FormatIso8601(u.created)},
          {"last_login", u.last_login == Time{}
                             ? Json(nullptr)
                             : Json(FormatIso8601(u.last_login))}};
}

Json AuditJson(const storage::AuditRecord& a) {
  return {{"id", a.id},         {"time", FormatIso8601(a.time)},
          {"actor", a.actor},   {"action", a.action},
          {"target", a.target}, {"outcome", a.outcome},
          {"detail", a.detail}, {"remote", a.remote}};
}

Json SiteJson(const geo::SiteOrigin& site) {
  return {{"lat_deg", site.origin.lat_deg},
          {"lon_deg", site.origin.lon_deg},
          {"alt_m", site.origin.alt_m},
          {"x_axis_from_east_rad", site.x_axis_from_east_rad}};
}

Json SensorPanelJson(const SensorPanel& s) {
  const mapping::SensorHealth& h = s.health;
  Json flags = Json::array();
  for (std::string_view f : mapping::SensorFlagNames(h.flags)) {
    flags.push_back(std::string(f));
  }
  Json j{
      {"sensor_id", s.sensor_id},
      {"gas", s.gas},
      {"kind", s.kind},
      {"state", mapping::IsTrusted(h.flags) ? "ok" : "flagged"},
      {"flags", std::move(flags)},
      {"calibration", nullptr},
      {"last_bump", s.last_bump ? PanelEventJson(*s.last_bump) : Json(nullptr)},
      {"last_calibration", s.last_calibration
                               ? PanelEventJson(*s.last_calibration)
                               : Json(nullptr)},
      {"calibrated_on_robot", nullptr},
      {"calibration_due",
       h.calibration_due_s ? Iso(*h.calibration_due_s) : Json(nullptr)},
      {"bump_due", h.bump_due_s ? Iso(*h.bump_due_s) : Json(nullptr)},
      {"bump_due_before_next_mission", h.bump_due_before_next_mission},
      {"latest", nullptr}};
  if (s.onboard) {
    j["calibrated_on_robot"] = {
        {"calibrated_at", s.onboard->calibrated_at_s
                              ? Iso(*s.onboard->calibrated_at_s)
                              : Json(nullptr)},
        {"bump_tested_at", s.onboard->bump_tested_at_s
                               ? Iso(*s.onboard->bump_tested_at_s)
                               : Json(nullptr)},
        {"bump_passed", s.onboard->bump_tested_at_s
                            ? Json(s.onboard->bump_passed)
                            : Json(nullptr)}};
  }
  if (s.calibration) {
    const auto& c = *s.calibration;
    j["calibration"] = {
        {"id", c.id},
        {"version", c.version},
        {"model", std::string(mapping::CalibrationKindName(c.model.kind))},
        {"signal_unit", c.model.signal_unit},
        {"unit", c.model.unit},
        {"by", c.created_by},
        {"at", FormatIso8601(c.created)},
        {"reference_gas", c.reference_gas},
        {"fit_rms", RoundToPlaces(c.fit_rms, 4)},
        {"t90_s", RoundToPlaces(c.t90_s, 1)}};
  }
  if (s.latest) {
    const SensorPanel::Latest& l = *s.latest;
    Json latest{{"value", RoundToPlaces(l.value, 4)},
                {"unit", l.unit},
                {"at", Iso(l.t_s)},
                {"calibration_id", l.calibration_id}};
    if (l.raw) {
      latest["raw"] = RoundToPlaces(l.raw->value, 5);
      latest["raw_unit"] = l.raw->unit;
      if (l.raw->temperature_c) {
        latest["temperature_c"] = RoundToPlaces(*l.raw->temperature_c, 2);
      }
      if (l.raw->uptime_s)
        latest["uptime_s"] = RoundToPlaces(*l.raw->uptime_s, 1);
    }
    j["latest"] = std::move(latest);
  }
  return j;
}

Json SensorPanelsJson(const std::vector<SensorPanel>& sensors) {
  Json out = Json::array();
  for (const SensorPanel& s : sensors) out.push_back(SensorPanelJson(s));
  return out;
}

Json SiteFrameJson(const SiteFrameService::View& view) {
  Json j = SiteJson(view.site);
  j["source"] = view.source;
  if (view.fit) {
    const auto& f = *view.fit;
    j["fit"] = {{"correspondences", f.correspondences},
                {"rms_residual_m", std::round(f.rms_residual_m * 100) / 100},
                {"x_axis_sigma_deg",
                 std::round(f.yaw_sigma_rad * 180 / M_PI * 1000) / 1000},
                {"origin_sigma_m", std::round(f.origin_sigma_m * 100) / 100},
                {"fitted", FormatIso8601(view.applied_at)}};
  }
  return j;
}

Json PointsJson(const std::vector<std::array<double, 2>>& points) {
  Json arr = Json::array();
  for (const auto& p : points) {
    arr.push_back(
        {std::round(p[0] * 1000) / 1000, std::round(p[1] * 1000) / 1000});
  }
  return arr;
}

std::string Base64Encode(const std::vector<uint8_t>& in) {
  static constexpr char kTable[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = in[i] << 16;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (in[i] << 16) | (in[i + 1] << 8);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::vector<std::string> TileFrames(
    const mapping::OccupancyGrid& grid,
    const std::vector<mapping::TileIndex>& tiles, std::size_t tiles_per_frame) {
  std::vector<std::string> frames;
  for (std::size_t start = 0; start < tiles.size(); start += tiles_per_frame) {
    Json list = Json::array();
    for (std::size_t i = start;
         i < std::min(tiles.size(), start + tiles_per_frame); ++i) {
      list.push_back({{"tx", tiles[i].x},
                      {"ty", tiles[i].y},
                      {"data", Base64Encode(grid.TileBytes(tiles[i]))}});
    }
    frames.push_back(Dump({{"type", "tiles"}, {"tiles", std::move(list)}}));
  }
  return frames;
}

}  // namespace canary::server
