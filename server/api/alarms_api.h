// /api/alarms: the alarm history (filtered, paged), one alarm with its
// lifecycle, its CAP message, the operator's acknowledgement, and the export
// of the whole history (CSV, GeoJSON, KML, CAP; docs/api.md). Pipeline thread
// (the database and the alarm book live there); answers, never throws out.
#ifndef CANARY_SERVER_API_ALARMS_API_H_
#define CANARY_SERVER_API_ALARMS_API_H_

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>

#include "server/api/answer.h"
#include "server/api/api_call.h"
#include "server/auth/auth_service.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/gas_alarms.h"
#include "server/core/storage_health.h"
#include "server/net/http_message.h"
#include "storage/station_store.h"

namespace canary::server {

// What the API handlers count, for /api/health; cumulative, any thread.
struct ApiCounters {
  // Requests refused for a malformed or unknown query parameter.
  std::atomic<uint64_t> bad_parameters{0};
  std::atomic<uint64_t> alarm_exports{0};         // Served.
  std::atomic<uint64_t> alarm_exports_failed{0};  // Storage or disk errors.
  std::atomic<uint64_t> readings_exports{0};
  std::atomic<uint64_t> readings_exports_failed{0};
};

class AlarmsApi {
 public:
  struct Deps {
    storage::StationStore* store = nullptr;
    StorageHealth* health = nullptr;
    AlarmBook* book = nullptr;
    GasAlarms* rules = nullptr;
    AuthService* auth = nullptr;  // Acknowledgements are audited.
    const Clock* clock = nullptr;
    ApiCounters* counters = nullptr;
    // The export's pages take turns here (the pipeline).
    boost::asio::io_context* turns = nullptr;
    // An alarm acknowledged, as stored (for the dashboards).
    std::function<void(const storage::AlarmRecord&)> acknowledged;
  };
  // Everything in 'deps' outlives the API.
  explicit AlarmsApi(Deps deps) : deps_(std::move(deps)) {}

  // GET /api/alarms?...: a page of the history, newest first, and the
  // total that match (server/api/alarm_query.h).
  HttpResponse List(const HttpRequest& request, const ApiCall& call);
  // GET /api/alarms/{id}: the alarm and its lifecycle steps.
  HttpResponse WithHistory(const HttpRequest& request, const ApiCall& call);
  // GET /api/alarms/{id}/cap: the alarm as a CAP 1.2 message.
  HttpResponse Cap(const HttpRequest& request, const ApiCall& call);
  // POST /api/alarms/{id}/ack: acknowledged by the caller, once (409
  // after), audited; a latched alarm whose gas is gone clears now.
  HttpResponse Acknowledge(const HttpRequest& request, const ApiCall& call);
  // GET /api/alarms/export?format=...&filters: spooled a page per turn on
  // deps.turns, then streamed (server/api/export_job.h).
  void StartExport(const HttpRequest& request, Respond respond);

 private:
  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ALARMS_API_H_
