#include "server/api/alarm_export.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "common/geo/mgrs.h"

namespace canary::server {
namespace {

using Json = nlohmann::json;

// Shortest round-trip form of a double, for text formats ("12.5", "0.1").
std::string Number(double v) {
  if (!std::isfinite(v)) return "0";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// Degrees with 7 decimals (about 1 cm), as RFC 7946 advises at most.
std::string Degrees(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.7f", v);
  return buf;
}

std::string Mgrs(const storage::AlarmRecord& a) {
  return a.mgrs.empty() ? geo::ToMgrs(a.lat_deg, a.lon_deg).value_or("")
                        : a.mgrs;
}

std::string AckedTime(const storage::AlarmRecord& a) {
  return a.acked_by.empty() ? "" : FormatIso8601(a.acked);
}

std::string ClearedTime(const storage::AlarmRecord& a) {
  return a.state == "cleared" ? FormatIso8601(a.cleared) : "";
}

std::string XmlEscape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        // XML 1.0 has no control characters but tab, newline and return.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' &&
            c != '\r') {
          out += ' ';
        } else {
          out += c;
        }
    }
  }
  return out;
}

class CsvWriter : public AlarmExportWriter {
 public:
  explicit CsvWriter(std::ostream* out) : out_(*out) {}
  void Begin() override {
    out_ << "alarm_id,time_utc,received_utc,robot,source,sensor_id,gas,value,"
            "unit,level,threshold,local_x_m,local_y_m,local_z_m,lat_deg,"
            "lon_deg,alt_m,mgrs,acknowledged_by,acknowledged_utc,condition,"
            "state,peak_value,peak_local_x_m,peak_local_y_m,cleared_utc,"
            "sensor_flags,calibration_id\r\n";
  }
  void Write(const storage::AlarmRecord& a) override {
    out_ << a.id << ',' << FormatIso8601(a.time) << ','
         << FormatIso8601(a.received) << ',' << CsvField(a.robot) << ','
         << CsvField(a.source) << ',' << CsvField(a.sensor_id) << ','
         << CsvField(a.gas) << ',' << Number(a.value) << ',' << CsvField(a.unit)
         << ',' << CsvField(a.level) << ',' << Number(a.threshold) << ','
         << Number(a.x_m) << ',' << Number(a.y_m) << ',' << Number(a.z_m) << ','
         << Degrees(a.lat_deg) << ',' << Degrees(a.lon_deg) << ','
         << Number(a.alt_m) << ',' << CsvField(Mgrs(a)) << ','
         << CsvField(a.acked_by) << ',' << AckedTime(a) << ','
         << CsvField(a.condition) << ',' << CsvField(a.state) << ','
         << Number(a.peak_value) << ',' << Number(a.peak_x_m) << ','
         << Number(a.peak_y_m) << ',' << ClearedTime(a) << ','
         << CsvField(a.sensor_flags) << ',' << a.calibration_id << "\r\n";
  }
  void End() override {}

 private:
  std::ostream& out_;
};

Json Properties(const storage::AlarmRecord& a) {
  return {
      {"alarm_id", a.id},
      {"time", FormatIso8601(a.time)},
      {"received", FormatIso8601(a.received)},
      {"robot", a.robot},
      {"source", a.source},
      {"sensor_id", a.sensor_id},
      {"gas", a.gas},
      {"value", a.value},
      {"unit", a.unit},
      {"level", a.level},
      {"threshold", a.threshold},
      {"local_x_m", a.x_m},
      {"local_y_m", a.y_m},
      {"local_z_m", a.z_m},
      {"mgrs", Mgrs(a)},
      {"acknowledged_by",
       a.acked_by.empty() ? Json(nullptr) : Json(a.acked_by)},
      {"acknowledged", a.acked_by.empty() ? Json(nullptr) : Json(AckedTime(a))},
      {"condition", a.condition},
      {"state", a.state},
      {"peak_value", a.peak_value},
      {"peak_local_x_m", a.peak_x_m},
      {"peak_local_y_m", a.peak_y_m},
      {"cleared", a.state == "cleared" ? Json(ClearedTime(a)) : Json(nullptr)},
      // Flagged, not hidden: the sensor was overdue, failed its bump test,
      // warming up or out of range when it measured this.
      {"sensor_flags", a.sensor_flags},
      {"sensor_trusted", a.sensor_flags.empty()},
      {"calibration_id", a.calibration_id}};
}

class GeoJsonWriter : public AlarmExportWriter {
 public:
  explicit GeoJsonWriter(std::ostream* out) : out_(*out) {}
  void Begin() override {
    out_ << "{\"type\":\"FeatureCollection\",\"features\":[";
  }
  void Write(const storage::AlarmRecord& a) override {
    // RFC 7946: [longitude, latitude, altitude], at most 7 decimals.
    const auto round7 = [](double v) { return std::round(v * 1e7) / 1e7; };
    const Json feature = {{"type", "Feature"},
                          {"id", a.id},
                          {"geometry",
                           {{"type", "Point"},
                            {"coordinates",
                             {round7(a.lon_deg), round7(a.lat_deg),
                              std::round(a.alt_m * 1000) / 1000}}}},
                          {"properties", Properties(a)}};
    out_ << (first_ ? "\n" : ",\n") << feature.dump();
    first_ = false;
  }
  void End() override { out_ << "\n]}\n"; }

 private:
  std::ostream& out_;
  bool first_ = true;
};

// KML colours are aabbggrr.
constexpr struct {
  const char* level;
  const char* colour;
} kKmlStyles[] = {
    {"A1", "ff00d7ff"},    // Amber.
    {"A2", "ff0080ff"},    // Orange.
    {"IDLH", "ff0000ff"},  // Red.
};

class KmlWriter : public AlarmExportWriter {
 public:
  explicit KmlWriter(std::ostream* out) : out_(*out) {}
  void Begin() override {
    out_ << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n"
            "<name>Canary gas alarms</name>\n";
    for (const auto& s : kKmlStyles) {
      out_ << "<Style id=\"level-" << s.level << "\"><IconStyle><color>"
           << s.colour
           << "</color><scale>1.2</scale></IconStyle><LabelStyle><color>"
           << s.colour << "</color></LabelStyle></Style>\n";
    }
  }
  void Write(const storage::AlarmRecord& a) override {
    const std::string name =
        a.gas + " " + a.level + " " + Number(a.value) + " " + a.unit;
    out_ << "<Placemark id=\"alarm-" << a.id << "\"><name>" << XmlEscape(name)
         << "</name>\n<description>" << XmlEscape(Description(a))
         << "</description>\n<TimeStamp><when>" << FormatIso8601(a.time)
         << "</when></TimeStamp>\n<styleUrl>#level-" << XmlEscape(a.level)
         << "</styleUrl>\n<ExtendedData>";
    const Json properties = Properties(a);
    for (const auto& [key, value] : properties.items()) {
      out_ << "<Data name=\"" << XmlEscape(key) << "\"><value>"
           << XmlEscape(value.is_string() ? value.get<std::string>()
                        : value.is_null() ? ""
                                          : value.dump())
           << "</value></Data>";
    }
    out_ << "</ExtendedData>\n<Point><coordinates>" << Degrees(a.lon_deg) << ','
         << Degrees(a.lat_deg) << ',' << Number(a.alt_m)
         << "</coordinates></Point></Placemark>\n";
  }
  void End() override { out_ << "</Document>\n</kml>\n"; }

  static std::string Description(const storage::AlarmRecord& a) {
    return a.gas + " " + Number(a.value) + " " + a.unit + " (" + a.level +
           ", threshold " + Number(a.threshold) + ") measured by robot " +
           a.robot + " at " + FormatIso8601(a.time) + "; MGRS " +
           geo::FormatMgrsForReading(Mgrs(a)) + ", site (" + Number(a.x_m) +
           ", " + Number(a.y_m) + ") m" +
           (a.acked_by.empty() ? "; not acknowledged"
                               : "; acknowledged by " + a.acked_by) +
           (a.sensor_flags.empty() ? ""
                                   : "; SENSOR FLAGGED (" + a.sensor_flags +
                                         "): treat the value as uncertain");
  }

 private:
  std::ostream& out_;
};

bool Toxic(std::string_view gas) {
  return gas == "H2S" || gas == "CO" || gas == "SO2" || gas == "NO2" ||
         gas == "NH3" || gas == "CL2" || gas == "HCN";
}

class CapWriter : public AlarmExportWriter {
 public:
  CapWriter(const ExportContext& context, std::ostream* out)
      : context_(context), out_(*out) {}
  void Begin() override {
    const auto ns = context_.now.time_since_epoch().count();
    out_ << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<alert xmlns=\"urn:oasis:names:tc:emergency:cap:1.2\">\n"
         << "  <identifier>"
         << XmlEscape(context_.identifier.empty()
                          ? context_.sender + "-export-" + std::to_string(ns)
                          : context_.identifier)
         << "</identifier>\n"
         << "  <sender>" << XmlEscape(context_.sender) << "</sender>\n"
         << "  <sent>" << CapTime(context_.now) << "</sent>\n"
         << "  <status>" << XmlEscape(context_.status) << "</status>\n"
         << "  <msgType>Alert</msgType>\n"
         << "  <scope>Restricted</scope>\n"
         << "  <restriction>Rescue teams and site safety staff</restriction>\n"
         << "  <note>Gas alarms exported by the Canary station: one info "
            "block per alarm</note>\n";
  }
  void Write(const storage::AlarmRecord& a) override {
    const bool high = a.level == "A2" || a.level == "IDLH";
    const char* severity = a.level == "IDLH"
                               ? "Extreme"
                               : (a.level == "A2" ? "Severe" : "Moderate");
    const bool over = a.state == "cleared";
    out_ << "  <info>\n    <language>en-US</language>\n"
            "    <category>Safety</category>\n";
    if (Toxic(a.gas)) out_ << "    <category>CBRNE</category>\n";
    out_ << "    <event>" << XmlEscape(a.gas + " " + a.level + " gas alarm")
         << "</event>\n"
         << "    <responseType>"
         << (over ? "AllClear" : (high ? "Evacuate" : "Monitor"))
         << "</responseType>\n"
         << "    <urgency>" << (over ? "Past" : "Immediate") << "</urgency>\n"
         << "    <severity>" << severity << "</severity>\n"
         << "    <certainty>Observed</certainty>\n"
         << "    <onset>" << CapTime(a.time) << "</onset>\n"
         << "    <senderName>Canary operator station</senderName>\n"
         << "    <headline>"
         << XmlEscape(a.gas + " " + Number(a.value) + " " + a.unit + " (" +
                      a.level + ") at MGRS " +
                      geo::FormatMgrsForReading(Mgrs(a)))
         << "</headline>\n"
         << "    <description>" << XmlEscape(KmlWriter::Description(a))
         << "</description>\n";
    if (high && !over) {
      out_ << "    <instruction>Do not enter without breathing apparatus; "
              "leave the area upwind</instruction>\n";
    }
    const std::pair<std::string, std::string> params[] = {
        {"alarmId", std::to_string(a.id)},
        {"gas", a.gas},
        {"value", Number(a.value)},
        {"unit", a.unit},
        {"alarmLevel", a.level},
        {"threshold", Number(a.threshold)},
        {"robotId", a.robot},
        {"sensorId", a.sensor_id},
        {"source", a.source},
        {"mgrs", Mgrs(a)},
        {"siteX_m", Number(a.x_m)},
        {"siteY_m", Number(a.y_m)},
        {"acknowledgedBy", a.acked_by},
        {"alarmState", a.state},
        {"peakValue", Number(a.peak_value)},
        {"clearedAt", ClearedTime(a)},
        {"sensorFlags", a.sensor_flags},
    };
    for (const auto& [name, value] : params) {
      if (value.empty()) continue;
      out_ << "    <parameter><valueName>" << XmlEscape(name)
           << "</valueName><value>" << XmlEscape(value)
           << "</value></parameter>\n";
    }
    // A 10 m circle: the reading's place with the localisation's slack.
    out_ << "    <area>\n      <areaDesc>"
         << XmlEscape("Where robot " + a.robot + " measured it, MGRS " +
                      geo::FormatMgrsForReading(Mgrs(a)))
         << "</areaDesc>\n      <circle>" << Degrees(a.lat_deg) << ','
         << Degrees(a.lon_deg) << " 0.01</circle>\n    </area>\n  </info>\n";
  }
  void End() override { out_ << "</alert>\n"; }

 private:
  ExportContext context_;
  std::ostream& out_;
};

}  // namespace

Result<ExportFormat> ParseExportFormat(std::string_view name) {
  if (name == "csv") return ExportFormat::kCsv;
  if (name == "geojson") return ExportFormat::kGeoJson;
  if (name == "kml") return ExportFormat::kKml;
  if (name == "cap") return ExportFormat::kCap;
  return MakeError("bad_parameter", "format must be csv, geojson, kml or cap");
}

std::string_view ExportContentType(ExportFormat format) {
  switch (format) {
    case ExportFormat::kCsv:
      return "text/csv; charset=utf-8; header=present";
    case ExportFormat::kGeoJson:
      return "application/geo+json";
    case ExportFormat::kKml:
      return "application/vnd.google-earth.kml+xml";
    case ExportFormat::kCap:
      return "application/xml";
  }
  return "application/octet-stream";
}

std::string_view ExportFileExtension(ExportFormat format) {
  switch (format) {
    case ExportFormat::kCsv:
      return "csv";
    case ExportFormat::kGeoJson:
      return "geojson";
    case ExportFormat::kKml:
      return "kml";
    case ExportFormat::kCap:
      return "cap.xml";
  }
  return "bin";
}

std::unique_ptr<AlarmExportWriter> MakeAlarmExportWriter(
    ExportFormat format, const ExportContext& context, std::ostream* out) {
  switch (format) {
    case ExportFormat::kCsv:
      return std::make_unique<CsvWriter>(out);
    case ExportFormat::kGeoJson:
      return std::make_unique<GeoJsonWriter>(out);
    case ExportFormat::kKml:
      return std::make_unique<KmlWriter>(out);
    case ExportFormat::kCap:
      return std::make_unique<CapWriter>(context, out);
  }
  return nullptr;
}

std::string CapTime(Time t) {
  // "2026-12-20T08:40:12.345Z" less its fraction and zone.
  return FormatIso8601(t).substr(0, 19) + "-00:00";
}

// RFC 4180: a field with a comma, quote or line break is quoted, quotes
// doubled. A leading '=', '+', '-' or '@' would be read as a formula by
// spreadsheets (CSV injection): such text fields get a leading quote mark.
std::string CsvField(std::string_view s, bool text) {
  std::string v(s);
  if (text && !v.empty() &&
      (v[0] == '=' || v[0] == '+' || v[0] == '-' || v[0] == '@')) {
    v.insert(v.begin(), '\'');
  }
  if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) {
    out += c;
    if (c == '"') out += '"';
  }
  return out + "\"";
}

std::string ExportNumber(double v) { return Number(v); }

}  // namespace canary::server
