// Station, the HTTP application: every /api/ request's access check and
// routing, and the handlers that read or change pipeline state (alarms,
// commands, gas maps, robots). Becoming handler files in server/api (issue
// 25).
#include <unistd.h>

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/geo/mgrs.h"
#include "common/logging.h"
#include "common/security/token.h"
#include "mapping/features/known_rigs.h"
#include "mapping/grid/map_export.h"
#include "robot-link/protocol/codec.h"
#include "server/api/accounts_api.h"
#include "server/api/alarm_export.h"
#include "server/api/alarm_query.h"
#include "server/api/answer.h"
#include "server/api/export_job.h"
#include "server/api/query_params.h"
#include "server/api/spool_file.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/app/traffic_capture.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::ParseAlarmId;
using station_internal::SameOrigin;
using station_internal::Sv;
using station_internal::TumTrajectory;

namespace {

// Files the login page needs before anybody has logged in.
bool IsPublicFile(std::string_view path) {
  return path == "/login.html" || path == "/login.js" || path == "/style.css" ||
         path == "/theme.js" || path == "/favicon.ico";
}

std::string_view PathOf(std::string_view target) {
  return target.substr(0, target.find('?'));
}

// For the audit log: what a refused request tried.
std::string RequestLine(const HttpRequest& request) {
  return std::string(request.method_string()) + " " +
         std::string(PathOf(Sv(request.target()))).substr(0, 200);
}

bool IsAccountRoute(RouteId id) {
  switch (id) {
    case RouteId::kLogin:
    case RouteId::kLogout:
    case RouteId::kSession:
    case RouteId::kChangeOwnPassword:
    case RouteId::kUsers:
    case RouteId::kCreateUser:
    case RouteId::kChangeUser:
    case RouteId::kAudit:
      return true;
    default:
      return false;
  }
}

constexpr int kMaxPendingAccountCalls = 16;

}  // namespace

HttpResponse Station::PostCommand(const HttpRequest& request,
                                  const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& robot_id = call.params.at(0);
  auto it = robots_.find(robot_id);
  if (!robot_link::IsValidRobotId(robot_id) || it == robots_.end()) {
    return ErrorResponse(http::status::not_found, "unknown_robot",
                         "no robot '" + robot_id + "' has connected", v, ka);
  }
  const Json body = Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("command") ||
      !body["command"].is_string()) {
    return ErrorResponse(http::status::bad_request, "bad_command",
                         "body must be {\"command\": NAME, \"args\": {...}}", v,
                         ka);
  }
  const std::string name = body["command"].get<std::string>();
  const Json args = body.contains("args") && !body["args"].is_null()
                        ? body["args"]
                        : Json::object();
  auto decoded = robot_link::DecodeCommandArgs(name, Dump(args));
  if (!decoded) {
    return ErrorResponse(http::status::bad_request, decoded.error().code,
                         decoded.error().message, v, ka);
  }
  RobotState& robot = it->second;
  if (robot.session_id == 0 || robot.session.expired()) {
    return ErrorResponse(
        http::status::conflict, "robot_not_connected",
        "robot '" + robot_id + "' is not connected; the command was not sent",
        v, ka);
  }
  auto c = IssueCommand(robot, *decoded, call.actor());
  if (!c) {
    return ErrorResponse(http::status::service_unavailable, c.error().code,
                         c.error().message, v, ka);
  }
  // The operator's own motion command ends the station's mission.
  if (c->command != "set_thresholds") {
    missions_->OperatorCommanded(
        robot_id, c->command + " (#" + std::to_string(c->id) + ")");
  }
  return JsonResponse(http::status::accepted,
                      Dump({{"command", CommandJson(*c)}}), v, ka);
}

std::optional<HttpResponse> Station::CheckFileAccess(
    const HttpRequest& request) {
  const std::string_view path = PathOf(Sv(request.target()));
  if (IsPublicFile(path)) return std::nullopt;
  if (auth_->Authenticate(Sv(request[http::field::cookie]), Now()))
    return std::nullopt;
  // Pages send the browser to the login page; anything else is refused.
  if (path == "/" || path.ends_with(".html")) {
    HttpResponse res{http::status::see_other, request.version()};
    res.set(http::field::location, "/login.html");
    res.set(http::field::cache_control, "no-store");
    res.keep_alive(request.keep_alive());
    res.prepare_payload();
    return res;
  }
  return ErrorResponse(http::status::unauthorized, "unauthenticated",
                       "log in first", request.version(), request.keep_alive());
}

void Station::HandleApi(const HttpRequest& request, const std::string& remote,
                        std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  ApiCall call;
  call.remote = remote;
  call.identity = auth_->Authenticate(Sv(request[http::field::cookie]), Now());
  const RouteMatch match =
      MatchRoute(request.method(), PathOf(Sv(request.target())));
  const bool is_public = match.route && match.route->access == Access::kPublic;
  // Without a session every path answers 401, known or not: nobody learns
  // which endpoints exist before logging in.
  if (!call.identity && !is_public) {
    // A dashboard whose account was changed or disabled learns that its
    // session ended, whichever comes first: this or the feed's close.
    if (auth_->SessionEnded(Sv(request[http::field::cookie]))) {
      return respond(ErrorResponse(
          http::status::unauthorized, "session_ended",
          "your session was ended by a change to your account; log in again", v,
          ka));
    }
    return respond(ErrorResponse(http::status::unauthorized, "unauthenticated",
                                 "log in first (POST /api/login)", v, ka));
  }
  if (!match.route) {
    return respond(
        match.path_known
            ? ErrorResponse(
                  http::status::method_not_allowed, "method_not_allowed",
                  "not with " + std::string(request.method_string()), v, ka)
            : ErrorResponse(http::status::not_found, "not_found",
                            "no API endpoint " +
                                std::string(PathOf(Sv(request.target()))),
                            v, ka));
  }
  call.route = match.route;
  call.params = match.params;
  if (call.identity && !Allows(call.identity->role, call.route->access)) {
    if (IsStateChanging(request.method())) {
      auth_->Audit(call.actor(), "denied", RequestLine(request), "denied",
                   "role " + std::string(RoleName(call.identity->role)) +
                       ", needs " + std::string(AccessName(call.route->access)),
                   Now());
    }
    return respond(ErrorResponse(
        http::status::forbidden, "forbidden",
        "this needs the " + std::string(AccessName(call.route->access)) +
            " role; you are " + std::string(RoleName(call.identity->role)),
        v, ka));
  }
  if (IsStateChanging(request.method())) {
    // A page on another site must not act through the operator's browser:
    // SameSite=Strict keeps the cookie from cross-site requests, the origin
    // check and the per-session CSRF token stop the rest.
    if (!request[http::field::origin].empty() && !SameOrigin(request, tls_)) {
      return respond(ErrorResponse(http::status::forbidden, "cross_origin",
                                   "cross-origin request refused", v, ka));
    }
    if (!is_public && !security::ConstantTimeEquals(
                          Sv(request[beast::string_view(kCsrfHeader.data(),
                                                        kCsrfHeader.size())]),
                          call.identity->csrf_token)) {
      return respond(ErrorResponse(
          http::status::forbidden, "csrf",
          "missing or wrong " + std::string(kCsrfHeader) + " header", v, ka));
    }
  }
  if (IsAccountRoute(call.route->id)) {
    if (pending_account_calls_.fetch_add(1) >= kMaxPendingAccountCalls) {
      pending_account_calls_--;
      auto res = ErrorResponse(http::status::service_unavailable, "busy",
                               "too many logins at once; try again", v, ka);
      res.set(http::field::retry_after, "1");
      return respond(std::move(res));
    }
    net::post(auth_worker_, [this, request, call = std::move(call),
                             respond = std::move(respond)] {
      // Not pending once answered or failed.
      struct Done {
        std::atomic<int>& pending;
        ~Done() { pending--; }
      };
      AnswerOrFail("account handler", request.version(), respond, [&] {
        HttpResponse res;
        {
          Done done{pending_account_calls_};
          res = AnswerAccountCall(*auth_, request, call, Now());
        }
        respond(std::move(res));
      });
    });
    return;
  }
  if (call.route->id == RouteId::kPlanningMap) {
    return respond(PlanningMapResponse(request));  // Immutable: any thread.
  }
  if (call.route->id == RouteId::kRelocalize) {
    net::post(pipeline_, [this, request, call = std::move(call),
                          respond = std::move(respond)] {
      AnswerOrFail("relocalize API", request.version(), respond,
                   [&] { RelocalizeApi(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kMap3dVoxels ||
      call.route->id == RouteId::kMap3dOctomap ||
      call.route->id == RouteId::kScene3d ||
      call.route->id == RouteId::kGasMap3d ||
      call.route->id == RouteId::kFeatureMapPly ||
      call.route->id == RouteId::kFeatureMapPcd) {
    return respond(Site3dResponse(request, call));  // Thread-safe.
  }
  if (call.route->id == RouteId::kPlan ||
      call.route->id == RouteId::kRobotGoal ||
      call.route->id == RouteId::kRobotExplore) {
    net::post(pipeline_, [this, request, call = std::move(call),
                          respond = std::move(respond)] {
      AnswerOrFail("mission API", request.version(), respond,
                   [&] { MissionApi(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kReadingsExport) {
    net::post(pipeline_, [this, request, respond = std::move(respond)] {
      AnswerOrFail("readings export", request.version(), respond,
                   [&] { StartReadingsExport(request, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kAlarmsExport) {
    net::post(pipeline_, [this, request, respond = std::move(respond)] {
      AnswerOrFail("alarm export", request.version(), respond,
                   [&] { StartAlarmExport(request, respond); });
    });
    return;
  }
  // The database and state live on the pipeline thread; answer from there.
  net::post(pipeline_, [this, request, call = std::move(call),
                        respond = std::move(respond)] {
    AnswerOrFail("API handler", request.version(), respond,
                 [&] { respond(PipelineApi(request, call)); });
  });
}

void Station::StartAlarmExport(const HttpRequest& request,
                               std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string_view target = Sv(request.target());
  const auto q = target.find('?');
  const std::string_view query =
      q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
  auto refuse = [&](const Error& e) {
    counters_.api_bad_parameters++;
    respond(ErrorResponse(http::status::bad_request, e.code, e.message, v, ka));
  };
  const auto format_name = QueryValue(query, "format");
  if (!format_name) {
    return refuse(
        {"bad_parameter", "format is required: csv, geojson, kml or cap"});
  }
  auto format = ParseExportFormat(*format_name);
  if (!format) return refuse(format.error());
  AlarmQueryOptions options;
  options.paging = false;
  options.other_keys = {"format"};
  auto filter = ParseAlarmQuery(query, options);
  if (!filter) return refuse(filter.error());

  const Time now = Now();
  std::string name_time = FormatIso8601(now).substr(0, 19);
  for (char& c : name_time) {
    if (c == ':') c = '-';
  }
  // The writer is made on the spool file's stream at 'begin'.
  struct State {
    storage::AlarmQuery query;
    std::unique_ptr<AlarmExportWriter> writer;
  };
  auto state = std::make_shared<State>();
  state->query = *filter;
  ExportSource source;
  source.what = "alarm export";
  source.content_type = std::string(ExportContentType(*format));
  source.filename = "canary-alarms-" + name_time + "." +
                    std::string(ExportFileExtension(*format));
  source.begin = [state, format = *format, now](std::ostream& out) {
    ExportContext context;
    context.now = now;
    state->writer = MakeAlarmExportWriter(format, context, &out);
    state->writer->Begin();
  };
  source.next_page = [this, state](std::ostream&) -> Result<ExportPage> {
    constexpr int64_t kPage = 1000;
    state->query.limit = kPage;
    auto page = store_.ListAlarms(state->query);
    if (!page) {
      storage_health_.Failed(page.error().message);
      return Unexpected{page.error()};
    }
    for (const auto& a : *page) state->writer->Write(a);
    const bool more = static_cast<int64_t>(page->size()) == kPage;
    if (more) state->query.before_id = page->back().id;
    return ExportPage{static_cast<int64_t>(page->size()), more};
  };
  source.end = [state](std::ostream&) { state->writer->End(); };
  source.done = [this, format = *format](bool ok, int64_t rows) {
    if (!ok) {
      counters_.alarm_exports_failed++;
      return;
    }
    counters_.alarm_exports++;
    CANARY_LOG(Info) << "alarm export: " << rows << " alarms as "
                     << ExportFileExtension(format);
  };
  StartExport(pipeline_, std::move(source), v, ka, std::move(respond));
}

HttpResponse Station::GasMapsList(const HttpRequest& request) {
  Json gases = Json::array();
  for (const auto& m : gas_maps_.List()) {
    gases.push_back({{"gas", m.gas},
                     {"unit", m.unit},
                     {"readings", m.readings},
                     {"flagged_readings", m.flagged_readings},
                     {"version", m.version},
                     {"bounds_m",
                      {{"min_x", m.min_x_m},
                       {"min_y", m.min_y_m},
                       {"max_x", m.max_x_m},
                       {"max_y", m.max_y_m}}}});
  }
  const auto& k = config_.gas_maps.kernel;
  return JsonResponse(http::status::ok,
                      Dump({{"gases", std::move(gases)},
                            {"method", "Kernel DM+V (Lilienthal et al. 2009)"},
                            {"kernel_width_m", k.kernel_width_m},
                            {"cell_size_m", k.cell_size_m},
                            {"recency_decay_per_s", k.recency_decay_per_s}}),
                      request.version(), request.keep_alive());
}

HttpResponse Station::GasMapJson(const HttpRequest& request,
                                 const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& gas = call.params.at(0);
  if (gas.empty() || gas.size() > 16 ||
      gas.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvw"
                            "xyz0123456789") != std::string::npos) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "a gas name is letters and digits, like H2S", v, ka);
  }
  const mapping::GasThresholds* t = gas_alarms_->ThresholdsFor(gas);
  // Sources are where the mean reaches half the A1 level (in the map's
  // unit); oxygen's hazard is a low value, so it has none.
  double floor = 0;
  if (t != nullptr && t->oxygen) {
    floor = std::nan("");
  } else if (t != nullptr) {
    floor = 0.5 * t->a1;
  }
  auto map = gas_maps_.Render(gas, floor);
  if (!map) {
    return ErrorResponse(map.error().code == "unknown_gas"
                             ? http::status::not_found
                             : http::status::unprocessable_entity,
                         map.error().code, map.error().message, v, ka);
  }
  const auto& m = **map;
  const auto& r = m.raster;
  auto floats = [](const std::vector<double>& in) {
    std::vector<float> out(in.begin(), in.end());
    return out;
  };
  auto sources = [&](const std::vector<mapping::GasHotSpot>& spots) {
    Json out = Json::array();
    for (const auto& s : spots) {
      const auto g = site_frame_->frame().ToGeodetic(s.x_m, s.y_m, 0);
      out.push_back({{"x_m", std::round(s.x_m * 100) / 100},
                     {"y_m", std::round(s.y_m * 100) / 100},
                     {"value", s.value},
                     {"confidence", s.confidence},
                     {"lat_deg", g.lat_deg},
                     {"lon_deg", g.lon_deg},
                     {"mgrs", geo::ToMgrs(g.lat_deg, g.lon_deg).value_or("")}});
    }
    return out;
  };
  Json thresholds = nullptr;
  if (t != nullptr && t->unit == m.unit) {
    thresholds = {{"a1", t->a1},
                  {"a2", t->a2},
                  {"idlh", t->idlh ? Json(*t->idlh) : Json(nullptr)},
                  {"direction", t->oxygen ? "o2" : "rising"}};
  }
  Json body = {{"gas", m.gas},
               {"unit", m.unit},
               {"version", m.version},
               {"readings", m.readings},
               {"flagged_readings", m.flagged_readings},
               {"kernel_width_m", config_.gas_maps.kernel.kernel_width_m},
               {"origin_x_m", r.origin_x_m},
               {"origin_y_m", r.origin_y_m},
               {"cell_size_m", r.cell_size_m},
               {"width", r.width},
               {"height", r.height},
               {"row_order", "row 0 at the lowest y, x fastest"},
               {"background_mean", r.background_mean},
               {"background_variance", r.background_variance},
               {"mean", floats(r.mean)},
               {"variance", floats(r.variance)},
               {"confidence", floats(r.confidence)},
               {"thresholds", thresholds},
               {"suspected_sources",
                {{"mean", sources(m.mean_sources)},
                 {"variance", sources(m.variance_sources)}}}};
  return JsonResponse(http::status::ok, Dump(body), v, ka);
}

HttpResponse Station::AlarmWithHistory(const HttpRequest& request,
                                       const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const auto id = ParseAlarmId(call.params.at(0));
  if (!id) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  auto alarm = store_.FindAlarm(*id);
  auto steps = store_.ListAlarmEvents(*id);
  if (!alarm || !steps) {
    const std::string m = alarm ? steps.error().message : alarm.error().message;
    storage_health_.Failed(m);
    return ErrorResponse(http::status::service_unavailable, "storage_error", m,
                         v, ka);
  }
  if (!alarm->has_value()) {
    return ErrorResponse(http::status::not_found, "not_found",
                         "no alarm " + call.params.at(0), v, ka);
  }
  Json history = Json::array();
  for (const auto& e : *steps) {
    history.push_back(
        {{"type", e.type},
         {"time", FormatIso8601(e.time)},
         {"level", e.level},
         {"value", e.value},
         {"x_m", e.position_known ? Json(e.x_m) : Json(nullptr)},
         {"y_m", e.position_known ? Json(e.y_m) : Json(nullptr)},
         {"user", e.user.empty() ? Json(nullptr) : Json(e.user)}});
  }
  Json j = AlarmJson(**alarm);
  j["history"] = std::move(history);
  return JsonResponse(http::status::ok, Dump({{"alarm", std::move(j)}}), v, ka);
}

HttpResponse Station::AlarmCap(const HttpRequest& request,
                               const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& id_text = call.params.at(0);
  const auto id = ParseAlarmId(id_text);
  if (!id) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  auto alarm = store_.FindAlarm(*id);
  if (!alarm) {
    storage_health_.Failed(alarm.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         alarm.error().message, v, ka);
  }
  if (!alarm->has_value()) {
    return ErrorResponse(http::status::not_found, "not_found",
                         "no alarm " + id_text, v, ka);
  }
  std::ostringstream out;
  ExportContext context;
  context.now = Now();
  context.identifier = context.sender + "-alarm-" + id_text;
  auto writer = MakeAlarmExportWriter(ExportFormat::kCap, context, &out);
  writer->Begin();
  writer->Write(**alarm);
  writer->End();
  return DownloadResponse(ExportContentType(ExportFormat::kCap), out.str(),
                          "canary-alarm-" + id_text + ".cap.xml", v, ka);
}

HttpResponse Station::AcknowledgeAlarm(const HttpRequest& request,
                                       const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& id_text = call.params.at(0);
  const auto parsed_id = ParseAlarmId(id_text);
  if (!parsed_id) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  const int64_t id = *parsed_id;
  const Time now = Now();
  if (auto s = store_.AcknowledgeAlarm(id, call.actor().name, now); !s) {
    const auto& e = s.error();
    if (e.code != "not_found" && e.code != "already_acknowledged")
      storage_health_.Failed(e.message);
    auth_->Audit(call.actor(), "alarm_ack", id_text, "failed", e.message, now);
    return ErrorResponse(e.code == "not_found" ? http::status::not_found
                         : e.code == "already_acknowledged"
                             ? http::status::conflict
                             : http::status::service_unavailable,
                         e.code, e.message, v, ka);
  }
  auto alarm = store_.FindAlarm(id);
  if (!alarm || !alarm->has_value()) {
    storage_health_.Failed(alarm ? "the acknowledged alarm is gone"
                                 : alarm.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         "acknowledged, but cannot read the alarm back", v, ka);
  }
  storage::AlarmRecord a = **alarm;
  // The acknowledgement in the alarm's history, and its lifecycle: a
  // latched alarm whose gas is gone clears now, and one nobody watches.
  gas_alarms_->Acknowledge(a, now);
  const mapping::AlarmPosition peak{a.peak_x_m, a.peak_y_m, a.peak_z_m,
                                    a.peak_position_known};
  alarms_->RecordStep(a, "acknowledged", now, a.peak_value, peak, a.acked_by);
  if (a.state == storage::AlarmState::kCleared && a.cleared == now) {
    alarms_->RecordStep(a, "cleared", now, a.peak_value, peak, "");
  }
  CANARY_LOG(Info) << "alarm " << id << " (" << a.gas << " " << a.level
                   << ", robot " << a.robot << ") acknowledged by "
                   << a.acked_by;
  auth_->Audit(call.actor(), "alarm_ack", id_text, "ok",
               a.gas + " " + a.level + " robot " + a.robot, now);
  const Json j = AlarmJson(a);
  live_.Broadcast(Dump({{"type", "alarm_ack"}, {"alarm", j}}), true);
  return JsonResponse(http::status::ok, Dump({{"alarm", j}}), v, ka);
}

HttpResponse Station::ProvisionRobotApi(const HttpRequest& request,
                                        const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const Json body = Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("id") ||
      !body["id"].is_string()) {
    return ErrorResponse(http::status::bad_request, "bad_request",
                         "body must be {\"id\": ID, \"kind\": ugv|uav} or "
                         "{\"id\": ID, \"rotate\": true}",
                         v, ka);
  }
  const std::string id = body["id"].get<std::string>();
  const bool rotate = body.value("rotate", false) == true;
  std::string kind = body.value("kind", std::string());
  if (!robot_link::IsValidRobotId(id)) {
    return ErrorResponse(http::status::bad_request, "bad_robot_id",
                         "robot ids are 1..32 of [A-Za-z0-9_-]", v, ka);
  }
  if (rotate) {
    auto existing = store_.FindRobot(id);
    if (!existing || !existing->has_value()) {
      return ErrorResponse(http::status::not_found, "not_found",
                           "robot '" + id + "' is unknown", v, ka);
    }
    kind = (*existing)->kind;
  } else if (kind != "ugv" && kind != "uav") {
    return ErrorResponse(http::status::bad_request, "bad_kind",
                         "kind must be ugv or uav", v, ka);
  }
  auto token = security::GenerateToken();
  if (!token) {
    return ErrorResponse(http::status::service_unavailable, "crypto",
                         token.error().message, v, ka);
  }
  const Time now = Now();
  if (auto s = store_.ProvisionRobot(id, kind, security::Sha256Hex(*token), now,
                                     rotate);
      !s) {
    auth_->Audit(call.actor(), rotate ? "robot_rotate" : "robot_add", id,
                 "failed", s.error().message, now);
    return ErrorResponse(s.error().code == "exists" ? http::status::conflict
                                                    : http::status::bad_request,
                         s.error().code, s.error().message, v, ka);
  }
  auth_->Audit(call.actor(), rotate ? "robot_rotate" : "robot_add", id, "ok",
               kind, now);
  CANARY_LOG(Info) << "robot " << id << " (" << kind << ") "
                   << (rotate ? "has a new token" : "provisioned") << " by "
                   << call.actor().name;
  // The token is shown this once; the station keeps only its hash.
  return JsonResponse(rotate ? http::status::ok : http::status::created,
                      Dump({{"id", id}, {"kind", kind}, {"token", *token}}), v,
                      ka);
}

void Station::CloseEndedDashboardSessions() {
  const Time now = Now();
  for (const auto& s : live_.Sessions()) {
    if (!auth_->SessionValid(s->principal(), now)) {
      CANARY_LOG(Info) << "dashboard " << s->remote()
                       << ": its login session ended; closing";
      s->Close(websocket::close_code::policy_error, "session ended");
    }
  }
}

HttpResponse Station::PipelineApi(const HttpRequest& request,
                                  const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string target(request.target());
  const auto q = target.find('?');
  const std::string query = q == std::string::npos ? "" : target.substr(q + 1);
  const RouteId route = call.route->id;
  if (route == RouteId::kPostCommand) return PostCommand(request, call);
  if (route == RouteId::kSensors || route == RouteId::kSensorHistory ||
      route == RouteId::kSensorBump || route == RouteId::kSensorCompare) {
    return SensorApi(request, call);
  }
  if (route == RouteId::kAcknowledgeAlarm)
    return AcknowledgeAlarm(request, call);
  if (route == RouteId::kAlarmCap) return AlarmCap(request, call);
  if (route == RouteId::kAlarm) return AlarmWithHistory(request, call);
  if (route == RouteId::kGasMaps) return GasMapsList(request);
  if (route == RouteId::kGasMap) return GasMapJson(request, call);
  if (route == RouteId::kMissions) return MissionsList(request);
  if (route == RouteId::kProvisionRobot)
    return ProvisionRobotApi(request, call);
  if (route == RouteId::kCommands) {
    bool bad = false;
    const int64_t limit = QueryInt(query, "limit", &bad).value_or(100);
    const std::string robot = QueryString(query, "robot");
    if (bad || limit < 1 || limit > 1000 ||
        (!robot.empty() && !robot_link::IsValidRobotId(robot))) {
      return ErrorResponse(http::status::bad_request, "bad_parameter",
                           "limit must be 1..1000 and robot a robot id", v, ka);
    }
    auto list = store_.ListCommands(robot, limit);
    if (!list) {
      storage_health_.Failed(list.error().message);
      return ErrorResponse(http::status::service_unavailable, "storage_error",
                           list.error().message, v, ka);
    }
    Json arr = Json::array();
    for (const auto& c : *list) arr.push_back(CommandJson(c));
    return JsonResponse(http::status::ok, Dump({{"commands", std::move(arr)}}),
                        v, ka);
  }
  if (route == RouteId::kHealth)
    return JsonResponse(http::status::ok, Dump(HealthJson()), v, ka);
  if (route == RouteId::kOccupancyPgm || route == RouteId::kOccupancyYaml) {
    auto image = mapping::RenderMapServerImage(grid_);
    if (!image) {
      return ErrorResponse(image.error().code == "empty_map"
                               ? http::status::not_found
                               : http::status::unprocessable_entity,
                           image.error().code, image.error().message, v, ka);
    }
    std::ostringstream out;
    if (route == RouteId::kOccupancyPgm) {
      mapping::WritePgm(*image, out);
      return DownloadResponse("image/x-portable-graymap", std::move(out).str(),
                              "occupancy.pgm", v, ka);
    }
    mapping::WriteMapServerYaml(*image, "occupancy.pgm", out);
    return DownloadResponse("application/yaml", std::move(out).str(),
                            "occupancy.yaml", v, ka);
  }
  if (route == RouteId::kTrajectoryTum) {
    const auto it = robots_.find(call.params[0]);
    if (it == robots_.end()) {
      return ErrorResponse(http::status::not_found, "unknown_robot",
                           "no robot " + call.params[0], v, ka);
    }
    if (it->second.slam_trajectory.empty()) {
      return ErrorResponse(
          http::status::not_found, "no_trajectory",
          "robot " + call.params[0] + " has no SLAM trajectory yet", v, ka);
    }
    return DownloadResponse("text/plain; charset=utf-8",
                            TumTrajectory(it->second.slam_trajectory),
                            call.params[0] + "-trajectory.tum", v, ka);
  }
  if (route == RouteId::kRobots) {
    Json arr = Json::array();
    for (const auto& [id, r] : robots_) arr.push_back(RobotViewJson(r));
    return JsonResponse(http::status::ok, Dump({{"robots", std::move(arr)}}), v,
                        ka);
  }
  if (route == RouteId::kAlarms) {
    auto filter = ParseAlarmQuery(query);
    if (!filter) {
      counters_.api_bad_parameters++;
      return ErrorResponse(http::status::bad_request, filter.error().code,
                           filter.error().message, v, ka);
    }
    const int64_t limit = filter->limit;
    const int64_t offset = filter->offset;
    auto alarms = store_.ListAlarms(*filter);
    auto total = store_.CountAlarms(*filter);
    if (!alarms || !total) {
      storage_health_.Failed(alarms ? total.error().message
                                    : alarms.error().message);
      return ErrorResponse(
          http::status::service_unavailable, "storage_error",
          alarms ? total.error().message : alarms.error().message, v, ka);
    }
    Json arr = Json::array();
    for (const auto& a : *alarms) arr.push_back(AlarmJson(a));
    return JsonResponse(http::status::ok,
                        Dump({{"alarms", std::move(arr)},
                              {"total", *total},
                              {"limit", limit},
                              {"offset", offset}}),
                        v, ka);
  }
  return ErrorResponse(http::status::internal_server_error, "internal",
                       "no handler for " + std::string(call.route->pattern), v,
                       ka);
}

}  // namespace canary::server
