#include "server/api/alarms_api.h"

#include <boost/beast/http.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "common/logging.h"
#include "server/api/alarm_export.h"
#include "server/api/alarm_query.h"
#include "server/api/export_job.h"
#include "server/api/query_params.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

namespace {

// An alarm id from a path segment: decimal digits only.
std::optional<int64_t> ParseAlarmId(const std::string& text) {
  if (text.empty() || text.size() > 18 ||
      text.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return std::stoll(text);
}

}  // namespace

HttpResponse AlarmsApi::List(const HttpRequest& request, const ApiCall&) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  auto filter = ParseAlarmQuery(QueryOf(request));
  if (!filter) {
    deps_.counters->bad_parameters++;
    return ErrorResponse(http::status::bad_request, filter.error().code,
                         filter.error().message, v, ka);
  }
  const int64_t limit = filter->limit;
  const int64_t offset = filter->offset;
  auto alarms = deps_.store->ListAlarms(*filter);
  auto total = deps_.store->CountAlarms(*filter);
  if (!alarms || !total) {
    const std::string& m =
        alarms ? total.error().message : alarms.error().message;
    deps_.health->Failed(m);
    return ErrorResponse(http::status::service_unavailable, "storage_error", m,
                         v, ka);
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

HttpResponse AlarmsApi::WithHistory(const HttpRequest& request,
                                    const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const auto id = ParseAlarmId(call.params.at(0));
  if (!id) {
    deps_.counters->bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  auto alarm = deps_.store->FindAlarm(*id);
  auto steps = deps_.store->ListAlarmEvents(*id);
  if (!alarm || !steps) {
    const std::string m = alarm ? steps.error().message : alarm.error().message;
    deps_.health->Failed(m);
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
        {{"type", storage::AlarmStepName(e.type)},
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

HttpResponse AlarmsApi::Cap(const HttpRequest& request, const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& id_text = call.params.at(0);
  const auto id = ParseAlarmId(id_text);
  if (!id) {
    deps_.counters->bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  auto alarm = deps_.store->FindAlarm(*id);
  if (!alarm) {
    deps_.health->Failed(alarm.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         alarm.error().message, v, ka);
  }
  if (!alarm->has_value()) {
    return ErrorResponse(http::status::not_found, "not_found",
                         "no alarm " + id_text, v, ka);
  }
  std::ostringstream out;
  ExportContext context;
  context.now = deps_.clock->Now();
  context.identifier = context.sender + "-alarm-" + id_text;
  auto writer = MakeAlarmExportWriter(ExportFormat::kCap, context, &out);
  writer->Begin();
  writer->Write(**alarm);
  writer->End();
  return DownloadResponse(ExportContentType(ExportFormat::kCap), out.str(),
                          "canary-alarm-" + id_text + ".cap.xml", v, ka);
}

HttpResponse AlarmsApi::Acknowledge(const HttpRequest& request,
                                    const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& id_text = call.params.at(0);
  const auto parsed_id = ParseAlarmId(id_text);
  if (!parsed_id) {
    deps_.counters->bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  const int64_t id = *parsed_id;
  const Time now = deps_.clock->Now();
  if (auto s = deps_.store->AcknowledgeAlarm(id, call.actor().name, now); !s) {
    const auto& e = s.error();
    if (e.code != "not_found" && e.code != "already_acknowledged")
      deps_.health->Failed(e.message);
    deps_.auth->Audit(call.actor(), "alarm_ack", id_text, "failed", e.message,
                      now);
    return ErrorResponse(e.code == "not_found" ? http::status::not_found
                         : e.code == "already_acknowledged"
                             ? http::status::conflict
                             : http::status::service_unavailable,
                         e.code, e.message, v, ka);
  }
  auto alarm = deps_.store->FindAlarm(id);
  if (!alarm || !alarm->has_value()) {
    deps_.health->Failed(alarm ? "the acknowledged alarm is gone"
                               : alarm.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         "acknowledged, but cannot read the alarm back", v, ka);
  }
  storage::AlarmRecord a = **alarm;
  // The acknowledgement in the alarm's history, and its lifecycle: a
  // latched alarm whose gas is gone clears now, and one nobody watches.
  deps_.rules->Acknowledge(a, now);
  const mapping::AlarmPosition peak{a.peak_x_m, a.peak_y_m, a.peak_z_m,
                                    a.peak_position_known};
  deps_.book->RecordStep(a, storage::AlarmStep::kAcknowledged, now,
                         a.peak_value, peak, a.acked_by);
  if (a.state == storage::AlarmState::kCleared && a.cleared == now) {
    deps_.book->RecordStep(a, storage::AlarmStep::kCleared, now, a.peak_value,
                           peak, "");
  }
  CANARY_LOG(Info) << "alarm " << id << " (" << a.gas << " " << a.level
                   << ", robot " << a.robot << ") acknowledged by "
                   << a.acked_by;
  deps_.auth->Audit(call.actor(), "alarm_ack", id_text, "ok",
                    a.gas + " " + a.level + " robot " + a.robot, now);
  if (deps_.acknowledged) deps_.acknowledged(a);
  return JsonResponse(http::status::ok, Dump({{"alarm", AlarmJson(a)}}), v, ka);
}

void AlarmsApi::StartExport(const HttpRequest& request, Respond respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string query = QueryOf(request);
  auto refuse = [&](const Error& e) {
    deps_.counters->bad_parameters++;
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

  const Time now = deps_.clock->Now();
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
    auto page = deps_.store->ListAlarms(state->query);
    if (!page) {
      deps_.health->Failed(page.error().message);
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
      deps_.counters->alarm_exports_failed++;
      return;
    }
    deps_.counters->alarm_exports++;
    CANARY_LOG(Info) << "alarm export: " << rows << " alarms as "
                     << ExportFileExtension(format);
  };
  server::StartExport(*deps_.turns, std::move(source), v, ka,
                      std::move(respond));
}

}  // namespace canary::server
