// The alarm history as files other tools open: CSV (one row per alarm,
// RFC 4180 quoting, ISO 8601 UTC times), GeoJSON (RFC 7946: a
// FeatureCollection of Points [lon, lat, alt]), KML 2.2 (Placemarks with a
// TimeStamp, ExtendedData and a style per level; opens in Google Earth) and
// CAP 1.2 (OASIS Common Alerting Protocol: one alert, one info block per
// alarm, each with its area circle). Written alarm by alarm to a stream,
// so an export of any size needs memory for one alarm.
#ifndef CANARY_SERVER_API_ALARM_EXPORT_H_
#define CANARY_SERVER_API_ALARM_EXPORT_H_

#include <memory>
#include <ostream>
#include <string>
#include <string_view>

#include "common/result.h"
#include "common/time.h"
#include "storage/station_store.h"

namespace canary::server {

enum class ExportFormat { kCsv, kGeoJson, kKml, kCap };

// "csv", "geojson", "kml", "cap"; fails on anything else.
Result<ExportFormat> ParseExportFormat(std::string_view name);
std::string_view ExportContentType(ExportFormat format);
std::string_view ExportFileExtension(ExportFormat format);

struct ExportContext {
  // CAP: <sender> and the prefix of <identifier>; the station's id.
  std::string sender = "canary-station";
  Time now{};  // CAP <sent>; the export's identifier.
  // CAP <status>: "Actual", or "Exercise" and "Test" for drills.
  std::string status = "Actual";
  // CAP <identifier>; empty: "<sender>-export-<now in ns>".
  std::string identifier;
};

class AlarmExportWriter {
 public:
  virtual ~AlarmExportWriter() = default;
  virtual void Begin() = 0;
  virtual void Write(const storage::AlarmRecord& alarm) = 0;
  virtual void End() = 0;
};

// A writer of 'format' into 'out' (which must outlive it).
std::unique_ptr<AlarmExportWriter> MakeAlarmExportWriter(
    ExportFormat format, const ExportContext& context, std::ostream* out);

// RFC 4180: a field with a comma, quote or line break is quoted, quotes
// doubled. A leading '=', '+', '-' or '@' would be read as a formula by
// spreadsheets (CSV injection): such text fields get a leading quote mark.
std::string CsvField(std::string_view s, bool text = true);
// A number as the exports write it: %.10g, "0" when not finite.
std::string ExportNumber(double v);

// CAP 1.2's time format: "2026-12-20T08:40:12-00:00" (UTC; CAP forbids
// "Z" and fractions).
std::string CapTime(Time t);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ALARM_EXPORT_H_
