// /api/sensors and /api/readings/export: each robot's gas sensors as their
// panels show them, one sensor's calibrations and events, a bump test
// recorded by the operator, a comparison against a reference instrument's
// log, and the export of the stored readings (CSV, GeoJSON; docs/api.md).
// Pipeline thread (the records and the readings' queue live there).
#ifndef CANARY_SERVER_API_SENSORS_API_H_
#define CANARY_SERVER_API_SENSORS_API_H_

#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>
#include <ostream>

#include "common/result.h"
#include "server/api/alarms_api.h"
#include "server/api/answer.h"
#include "server/api/api_call.h"
#include "server/api/export_job.h"
#include "server/auth/auth_service.h"
#include "server/core/clock.h"
#include "server/core/gas_sensors.h"
#include "server/core/readings_recorder.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/net/http_message.h"
#include "storage/sensor_store.h"

namespace canary::server {

class SensorsApi {
 public:
  struct Deps {
    const GasSensors* sensors = nullptr;
    ReadingsRecorder* recorder = nullptr;          // Flushed before a query.
    const SiteFrameService* site_frame = nullptr;  // Readings in WGS84.
    AuthService* auth = nullptr;                   // Bump tests audited.
    StorageHealth* health = nullptr;
    const Clock* clock = nullptr;
    ApiCounters* counters = nullptr;
    boost::asio::io_context* turns = nullptr;  // The export's pages.
    // A record was added (a bump test): reload them into 'sensors'.
    std::function<void()> records_changed;
  };
  // Everything in 'deps' outlives the API.
  explicit SensorsApi(Deps deps) : deps_(std::move(deps)) {}

  // The sensor records, once open; until then every route answers 503
  // "storage_error". 'store' outlives the API.
  void set_store(storage::SensorStore* store) { store_ = store; }

  // GET /api/sensors, GET /api/sensors/{robot}/{sensor}, POST
  // .../bump ({"applied", "response", "tolerance_pct", "time_to_alarm_s",
  // "passed", "gas", "note"}), POST .../compare (the reference log as CSV
  // or {"csv": ...}; ?max_lag_s=0..3600).
  HttpResponse Handle(const HttpRequest& request, const ApiCall& call);
  // GET /api/readings/export?format=csv|geojson&robot&sensor&gas&from&to&
  // after_id&limit: what waits to be stored is flushed first, then the
  // readings are spooled a page per turn on deps.turns.
  void StartReadingsExport(const HttpRequest& request, Respond respond);

 private:
  struct ReadingsExportJob;
  // Writes the next page of 'job' to 'out'.
  Result<ExportPage> ReadingsExportPage(ReadingsExportJob& job,
                                        std::ostream& out);

  const Deps deps_;
  storage::SensorStore* store_ = nullptr;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_SENSORS_API_H_
