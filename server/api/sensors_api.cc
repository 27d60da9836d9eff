#include "server/api/sensors_api.h"

#include <algorithm>
#include <boost/beast/http.hpp>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/logging.h"
#include "common/rounding.h"
#include "common/time.h"
#include "mapping/gas/csv_table.h"
#include "mapping/gas/reference_comparison.h"
#include "mapping/gas/sensor_health.h"
#include "robot-link/protocol/codec.h"
#include "server/api/alarm_export.h"
#include "server/api/export_job.h"
#include "server/api/query_params.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

namespace {

constexpr int64_t kMaxExportRows = 100'000;
constexpr size_t kMaxPlotPoints = 2000;

Json OptionalJson(const std::optional<double>& v) {
  return v ? Json(*v) : Json(nullptr);
}

// Optional numbers as empty cells.
std::string CsvNumber(const std::optional<double>& v) {
  return v ? ExportNumber(*v) : "";
}

Json CalibrationJson(const storage::CalibrationRecord& c) {
  Json cross = Json::object();
  for (const auto& [gas, k] : c.cross_sensitivity) cross[gas] = k;
  return {{"id", c.id},
          {"version", c.version},
          {"gas", c.gas},
          {"model", Json::parse(storage::CalibrationModelJson(c.model))},
          {"cross_sensitivity", std::move(cross)},
          {"by", c.created_by},
          {"at", FormatIso8601(c.created)},
          {"reference_gas", c.reference_gas},
          {"reference_concentration", c.reference_concentration},
          {"fit_rms", c.fit_rms},
          {"fit_points", c.fit_points},
          {"t90_s", c.t90_s},
          {"passed", c.passed},
          {"note", c.note}};
}

Json SensorEventJson(const storage::SensorEventRecord& e) {
  return {{"id", e.id},
          {"type", e.type},
          {"at", FormatIso8601(e.time)},
          {"passed", e.passed},
          {"gas", e.gas},
          {"applied", e.applied_concentration},
          {"response", e.response},
          {"tolerance_pct", e.tolerance_pct},
          {"time_to_alarm_s", e.time_to_alarm_s},
          {"calibration_id", e.calibration_id},
          {"by", e.by},
          {"note", e.note}};
}

std::vector<std::string_view> Split(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  while (true) {
    const size_t at = s.find(sep);
    out.push_back(s.substr(0, at));
    if (at == std::string_view::npos) break;
    s.remove_prefix(at + 1);
  }
  return out;
}

}  // namespace

HttpResponse SensorsApi::Handle(const HttpRequest& request,
                                const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const RouteId route = call.route->id;
  auto refuse = [&](http::status status, const std::string& code,
                    const std::string& message) {
    if (status == http::status::bad_request) deps_.counters->bad_parameters++;
    return ErrorResponse(status, code, message, v, ka);
  };
  if (store_ == nullptr) {
    return refuse(http::status::service_unavailable, "storage_error",
                  "the sensor records are not open");
  }
  const double now_s = ToUnixSeconds(deps_.clock->Now());
  if (route == RouteId::kSensors) {
    Json robots = Json::object();
    for (const std::string& id : deps_.sensors->Robots()) {
      robots[id] = SensorPanelsJson(deps_.sensors->RobotSensors(id, now_s));
    }
    return JsonResponse(http::status::ok, Dump({{"robots", std::move(robots)}}),
                        v, ka);
  }
  const std::string robot = call.params.at(0);
  const std::string sensor = call.params.at(1);
  if (!robot_link::IsValidRobotId(robot) || sensor.size() > 32) {
    return refuse(http::status::bad_request, "bad_parameter",
                  "a robot id and a sensor id of at most 32 characters");
  }
  if (route == RouteId::kSensorHistory) {
    auto calibrations = store_->ListCalibrations(robot, sensor);
    auto events = store_->ListEvents(robot, sensor, 200);
    if (!calibrations || !events) {
      const auto& e = !calibrations ? calibrations.error() : events.error();
      deps_.health->Failed(e.message);
      return refuse(http::status::service_unavailable, "storage_error",
                    e.message);
    }
    Json cals = Json::array(), evs = Json::array();
    for (const auto& c : *calibrations) cals.push_back(CalibrationJson(c));
    for (const auto& e : *events) evs.push_back(SensorEventJson(e));
    Json state = nullptr;
    for (const SensorPanel& s : deps_.sensors->RobotSensors(robot, now_s)) {
      if (s.sensor_id == sensor) state = SensorPanelJson(s);
    }
    return JsonResponse(http::status::ok,
                        Dump({{"robot", robot},
                              {"sensor_id", sensor},
                              {"state", std::move(state)},
                              {"calibrations", std::move(cals)},
                              {"events", std::move(evs)}}),
                        v, ka);
  }
  if (route == RouteId::kSensorBump) {
    const Json body = Json::parse(request.body(), nullptr, false);
    if (body.is_discarded() || !body.is_object()) {
      return refuse(http::status::bad_request, "bad_json",
                    "the body must be a JSON object");
    }
    auto number = [&](const char* key,
                      std::optional<double> fallback) -> std::optional<double> {
      if (!body.contains(key)) return fallback;
      if (!body[key].is_number()) return std::nullopt;
      const double x = body[key].get<double>();
      if (!std::isfinite(x) || x < 0) return std::nullopt;
      return x;
    };
    storage::SensorEventRecord e;
    e.robot = robot;
    e.sensor_id = sensor;
    e.type = "bump";
    e.time = deps_.clock->Now();
    e.by = call.actor().name;
    const auto applied = number("applied", std::nullopt);
    const auto response = number("response", std::nullopt);
    const auto tolerance = number("tolerance_pct", 20.0);
    const auto to_alarm = number("time_to_alarm_s", 0.0);
    if (!applied || !(*applied > 0) || !response || !tolerance ||
        *tolerance > 100 || !to_alarm) {
      return refuse(http::status::bad_request, "bad_field",
                    "a bump test needs 'applied' (> 0) and 'response' "
                    "concentrations, and may give 'tolerance_pct' (0-100, "
                    "default 20) and 'time_to_alarm_s' (>= 0)");
    }
    e.applied_concentration = *applied;
    e.response = *response;
    e.tolerance_pct = *tolerance;
    e.time_to_alarm_s = *to_alarm;
    if (body.contains("gas") && body["gas"].is_string()) {
      e.gas = body["gas"].get<std::string>().substr(0, 16);
    }
    if (body.contains("note") && body["note"].is_string()) {
      e.note = body["note"].get<std::string>().substr(0, 256);
    }
    const bool within = std::abs(e.response - e.applied_concentration) <=
                        e.tolerance_pct / 100 * e.applied_concentration;
    e.passed = within;
    if (body.contains("passed")) {
      if (!body["passed"].is_boolean()) {
        return refuse(http::status::bad_request, "bad_field",
                      "'passed' must be true or false");
      }
      e.passed = body["passed"].get<bool>();
    }
    auto id = store_->InsertEvent(e);
    if (!id) {
      deps_.health->Failed(id.error().message);
      return refuse(http::status::service_unavailable, "storage_error",
                    id.error().message);
    }
    e.id = *id;
    deps_.auth->Audit(call.actor(), "bump_test", robot + "/" + sensor, "ok",
                      e.passed ? "passed" : "failed", e.time);
    deps_.records_changed();
    return JsonResponse(
        http::status::created,
        Dump({{"event", SensorEventJson(e)}, {"within_tolerance", within}}), v,
        ka);
  }
  // kSensorCompare: the body is the reference instrument's log, as CSV or
  // (from the dashboard) a JSON object {"csv": "..."}.
  std::string csv = request.body();
  if (!csv.empty() && csv.front() == '{') {
    const Json body = Json::parse(csv, nullptr, false);
    if (body.is_discarded() || !body.is_object() || !body.contains("csv") ||
        !body["csv"].is_string()) {
      return refuse(http::status::bad_request, "bad_json",
                    "send the reference log as CSV, or as {\"csv\": \"...\"}");
    }
    csv = body["csv"].get<std::string>();
  }
  std::istringstream in(csv);
  auto table = mapping::ReadCsvTable(
      in, {{{"time", "t_s", "time_s"}, true},
           {{"value", "concentration", "reference"}, true}});
  if (!table) {
    return refuse(http::status::bad_request, table.error().code,
                  "reference log: " + table.error().message);
  }
  std::vector<mapping::TimedValue> reference;
  for (size_t i = 0; i < table->rows; ++i) {
    reference.push_back({table->values[0][i], table->values[1][i]});
  }
  std::sort(reference.begin(), reference.end(),
            [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  bool bad = false;
  const int64_t max_lag =
      QueryInt(QueryOf(request), "max_lag_s", &bad).value_or(120);
  if (bad || max_lag > 3600) {
    return refuse(http::status::bad_request, "bad_parameter",
                  "max_lag_s must be 0..3600");
  }
  deps_.recorder->Flush();
  storage::GasReadingQuery rq;
  rq.robot = robot;
  rq.sensor_id = sensor;
  rq.from =
      FromUnixSeconds(reference.front().t_s - static_cast<double>(max_lag));
  rq.to = FromUnixSeconds(reference.back().t_s + static_cast<double>(max_lag));
  rq.limit = kMaxExportRows;
  auto readings = store_->ListReadings(rq);
  if (!readings) {
    deps_.health->Failed(readings.error().message);
    return refuse(http::status::service_unavailable, "storage_error",
                  readings.error().message);
  }
  std::vector<mapping::TimedValue> series;
  std::string unit;
  for (const auto& r : *readings) {
    series.push_back({ToUnixSeconds(r.time), r.value});
    unit = r.unit;
  }
  std::sort(series.begin(), series.end(),
            [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  mapping::ReferenceComparisonOptions options;
  options.max_lag_s = static_cast<double>(max_lag);
  auto c = mapping::CompareWithReference(series, reference, options);
  if (!c) {
    return refuse(http::status::unprocessable_entity, c.error().code,
                  c.error().message + " (" + std::to_string(series.size()) +
                      " stored readings of " + robot + "/" + sensor +
                      " near the log's times)");
  }
  Json plot = Json::array();
  const size_t step = std::max<size_t>(1, c->compared.size() / kMaxPlotPoints);
  for (size_t i = 0; i < c->compared.size(); i += step) {
    const auto& p = c->compared[i];
    plot.push_back({RoundToPlaces(p.t_s, 3), RoundToPlaces(p.sensor, 4),
                    RoundToPlaces(p.reference, 4)});
  }
  return JsonResponse(
      http::status::ok,
      Dump({{"robot", robot},
            {"sensor_id", sensor},
            {"unit", unit},
            {"pairs", c->pairs},
            {"lag_s", c->lag_s},
            {"bias", RoundToPlaces(c->bias, 4)},
            {"rmse", RoundToPlaces(c->rmse, 4)},
            {"rmse_at_zero_lag", RoundToPlaces(c->rmse_at_zero_lag, 4)},
            {"correlation", RoundToPlaces(c->correlation, 4)},
            {"drift_per_hour", RoundToPlaces(c->drift_per_hour, 4)},
            {"drift_over_span", RoundToPlaces(c->drift_over_span, 4)},
            {"span_s", RoundToPlaces(c->span_s, 1)},
            {"mean_sensor", RoundToPlaces(c->mean_sensor, 4)},
            {"mean_reference", RoundToPlaces(c->mean_reference, 4)},
            {"fields", {"t_s", "sensor", "reference"}},
            {"series", std::move(plot)}}),
      v, ka);
}

// What a readings export still wants, from page to page.
struct SensorsApi::ReadingsExportJob {
  storage::GasReadingQuery query;
  int64_t remaining = 0;  // Rows still wanted.
  bool csv = true;
  bool first = true;
};

void SensorsApi::StartReadingsExport(const HttpRequest& request,
                                     Respond respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string query = QueryOf(request);
  auto refuse = [&](const std::string& message) {
    deps_.counters->bad_parameters++;
    respond(ErrorResponse(http::status::bad_request, "bad_parameter", message,
                          v, ka));
  };
  if (store_ == nullptr) {
    return respond(ErrorResponse(http::status::service_unavailable,
                                 "storage_error",
                                 "the sensor records are not open", v, ka));
  }
  // Every parameter is one of these, so a typo is an error, not ignored.
  for (std::string_view part : Split(query, '&')) {
    const std::string_view key = part.substr(0, part.find('='));
    if (key.empty()) continue;
    if (key != "format" && key != "robot" && key != "sensor" && key != "gas" &&
        key != "from" && key != "to" && key != "after_id" && key != "limit") {
      return refuse("unknown parameter '" + std::string(key) +
                    "' (format, robot, sensor, gas, from, to, after_id, "
                    "limit)");
    }
  }
  const std::string format = QueryString(query, "format");
  if (format != "csv" && format != "geojson") {
    return refuse("format is required: csv or geojson");
  }
  auto job = std::make_shared<ReadingsExportJob>();
  job->csv = format == "csv";
  for (auto [key, field] : {std::pair{"robot", &job->query.robot},
                            std::pair{"sensor", &job->query.sensor_id},
                            std::pair{"gas", &job->query.gas}}) {
    if (!QueryValue(query, key)) continue;
    const auto text = QueryDecoded(query, key);
    if (!text) return refuse(std::string(key) + " is badly percent-encoded");
    *field = *text;
  }
  if ((!job->query.robot.empty() &&
       !robot_link::IsValidRobotId(job->query.robot)) ||
      job->query.sensor_id.size() > 32 || job->query.gas.size() > 16) {
    return refuse("robot, sensor or gas is not a valid id");
  }
  for (const char* key : {"from", "to"}) {
    if (!QueryValue(query, key)) continue;
    const auto text = QueryDecoded(query, key);
    const auto t = text ? ParseIso8601(*text) : std::nullopt;
    if (!t) return refuse(std::string(key) + " must be an ISO 8601 UTC time");
    (std::string(key) == "from" ? job->query.from : job->query.to) = *t;
  }
  bool bad = false;
  job->query.after_id = QueryInt(query, "after_id", &bad);
  job->remaining = QueryInt(query, "limit", &bad).value_or(kMaxExportRows);
  if (bad || job->remaining < 1 || job->remaining > 10 * kMaxExportRows) {
    return refuse("after_id must be an id and limit 1..1000000");
  }
  ExportSource source;
  source.what = "readings export";
  source.spool_prefix = "canary-readings";
  source.content_type = job->csv ? "text/csv; charset=utf-8; header=present"
                                 : "application/geo+json";
  source.filename =
      job->csv ? "canary-readings.csv" : "canary-readings.geojson";
  source.begin = [csv = job->csv](std::ostream& out) {
    out.precision(10);
    if (csv) {
      // The names the rest of the API uses (docs/api.md, "Export columns").
      out << "id,time,received,robot,boot_id,seq,sensor_id,gas,value,unit,"
             "x_m,y_m,z_m,lat_deg,lon_deg,placement,raw_value,raw_unit,"
             "temperature_c,humidity_pct,uptime_s,cross_correction,"
             "calibration_id,sensor_flags,sensor_trusted,revisions\r\n";
    } else {
      out << "{\"type\":\"FeatureCollection\",\"features\":[";
    }
  };
  source.next_page = [this, job](std::ostream& out) {
    return ReadingsExportPage(*job, out);
  };
  source.end = [csv = job->csv](std::ostream& out) {
    if (!csv) out << "\n]}\n";
  };
  source.done = [this, csv = job->csv](bool ok, int64_t rows) {
    if (!ok) {
      deps_.counters->readings_exports_failed++;
      return;
    }
    deps_.counters->readings_exports++;
    CANARY_LOG(Info) << "readings export: " << rows << " readings as "
                     << (csv ? "CSV" : "GeoJSON");
  };
  deps_.recorder->Flush();  // What is waiting is part of the history.
  server::StartExport(*deps_.turns, std::move(source), v, ka,
                      std::move(respond));
}

Result<ExportPage> SensorsApi::ReadingsExportPage(ReadingsExportJob& job,
                                                  std::ostream& out) {
  // A page per pipeline turn, between robot messages.
  constexpr int64_t kPage = 5000;
  job.query.limit = std::min(kPage, job.remaining);
  auto page = store_->ListReadings(job.query);
  if (!page) {
    deps_.health->Failed(page.error().message);
    return Unexpected{page.error()};
  }
  for (const auto& r : *page) {
    // An unplaced reading (docs/robot-link.md § 3.10) has no position:
    // empty cells, null in GeoJSON, never the site origin.
    const bool known = r.position_known;
    const auto geo = deps_.site_frame->frame().ToGeodetic(r.x_m, r.y_m, r.z_m);
    const bool trusted = mapping::FlagsTrusted(r.flags);
    auto if_known = [&](double v) {
      return known ? CsvNumber(v) : std::string();
    };
    if (job.csv) {
      out << r.id << ',' << FormatIso8601(r.time) << ','
          << FormatIso8601(r.received) << ',' << CsvField(r.robot) << ','
          << CsvField(r.boot_id) << ',' << r.seq << ',' << CsvField(r.sensor_id)
          << ',' << CsvField(r.gas) << ',' << CsvNumber(r.value) << ','
          << CsvField(r.unit) << ',' << if_known(r.x_m) << ','
          << if_known(r.y_m) << ',' << if_known(r.z_m) << ','
          << if_known(geo.lat_deg) << ',' << if_known(geo.lon_deg) << ','
          << CsvField(r.placement) << ',' << CsvNumber(r.raw_value) << ','
          << CsvField(r.raw_unit) << ',' << CsvNumber(r.temperature_c) << ','
          << CsvNumber(r.humidity_pct) << ',' << CsvNumber(r.uptime_s) << ','
          << CsvNumber(r.cross_correction) << ',' << r.calibration_id << ','
          << CsvField(r.flags) << ',' << (trusted ? "true" : "false") << ','
          << r.revisions << "\r\n";
    } else {
      auto json_if_known = [&](double v, double scale) {
        return known ? Json(RoundToPlaces(v, scale)) : Json(nullptr);
      };
      const Json geometry = known ? Json{{"type", "Point"},
                                         {"coordinates",
                                          {RoundToPlaces(geo.lon_deg, 7),
                                           RoundToPlaces(geo.lat_deg, 7),
                                           RoundToPlaces(geo.alt_m, 3)}}}
                                  : Json(nullptr);
      const Json feature = {{"type", "Feature"},
                            {"id", r.id},
                            {"geometry", geometry},
                            {"properties",
                             {{"id", r.id},
                              {"time", FormatIso8601(r.time)},
                              {"received", FormatIso8601(r.received)},
                              {"robot", r.robot},
                              {"boot_id", r.boot_id},
                              {"seq", r.seq},
                              {"sensor_id", r.sensor_id},
                              {"gas", r.gas},
                              {"value", r.value},
                              {"unit", r.unit},
                              {"x_m", json_if_known(r.x_m, 3)},
                              {"y_m", json_if_known(r.y_m, 3)},
                              {"z_m", json_if_known(r.z_m, 3)},
                              {"lat_deg", json_if_known(geo.lat_deg, 8)},
                              {"lon_deg", json_if_known(geo.lon_deg, 8)},
                              {"placement", r.placement},
                              {"raw_value", OptionalJson(r.raw_value)},
                              {"raw_unit", r.raw_unit},
                              {"temperature_c", OptionalJson(r.temperature_c)},
                              {"humidity_pct", OptionalJson(r.humidity_pct)},
                              {"uptime_s", OptionalJson(r.uptime_s)},
                              {"cross_correction", r.cross_correction},
                              {"calibration_id", r.calibration_id},
                              {"sensor_flags", r.flags},
                              {"sensor_trusted", trusted},
                              {"revisions", r.revisions}}}};
      out << (job.first ? "\n" : ",\n") << Dump(feature);
    }
    job.first = false;
  }
  job.remaining -= static_cast<int64_t>(page->size());
  const bool more = static_cast<int64_t>(page->size()) == job.query.limit &&
                    job.remaining > 0;
  if (more) job.query.after_id = page->back().id;
  return ExportPage{static_cast<int64_t>(page->size()), more};
}

}  // namespace canary::server
