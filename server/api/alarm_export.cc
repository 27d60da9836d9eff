#include "server/api/alarm_export.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "common/geo/mgrs.h"
#include "mapping/gas/sensor_health.h"
#include "server/views/json_views.h"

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

// The columns of the CSV export, in order: AlarmJson's names (one name
// per quantity across the API, docs/api.md "Export columns").
constexpr const char* kAlarmColumns[] = {"id",
                                         "time",
                                         "received",
                                         "robot",
                                         "boot_id",
                                         "seq",
                                         "source",
                                         "sensor_id",
                                         "gas",
                                         "value",
                                         "unit",
                                         "level",
                                         "threshold",
                                         "condition",
                                         "state",
                                         "position_known",
                                         "x_m",
                                         "y_m",
                                         "z_m",
                                         "lat_deg",
                                         "lon_deg",
                                         "alt_m",
                                         "mgrs",
                                         "georef",
                                         "peak_value",
                                         "peak_x_m",
                                         "peak_y_m",
                                         "peak_z_m",
                                         "peak_time",
                                         "cleared_at",
                                         "acked_by",
                                         "acked_at",
                                         "robot_time",
                                         "sensor_flags",
                                         "sensor_trusted",
                                         "calibration_id"};

// A JSON value as a CSV cell: null empty, numbers as the exports write
// them, text quoted (and defused) as text.
std::string CsvCell(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number()) return Number(v.get<double>());
  if (v.is_string()) return CsvField(v.get<std::string>());
  return CsvField(v.dump());
}

class CsvWriter : public AlarmExportWriter {
 public:
  explicit CsvWriter(std::ostream* out) : out_(*out) {}
  void Begin() override {
    bool first = true;
    for (const char* c : kAlarmColumns) {
      out_ << (first ? "" : ",") << c;
      first = false;
    }
    out_ << "\r\n";
  }
  void Write(const storage::AlarmRecord& a) override {
    const Json j = AlarmJson(a);
    bool first = true;
    for (const char* c : kAlarmColumns) {
      const auto it = j.find(c);
      out_ << (first ? "" : ",") << (it == j.end() ? "" : CsvCell(*it));
      first = false;
    }
    out_ << "\r\n";
  }
  void End() override {}

 private:
  std::ostream& out_;
};

// The alarm as the API shows it (AlarmJson), for GeoJSON properties and
// KML ExtendedData alike.
Json Properties(const storage::AlarmRecord& a) { return AlarmJson(a); }

// "MGRS 33U VS 12345 67890, site (12.5, -3) m", or that the position is
// unknown.
std::string Where(const storage::AlarmRecord& a) {
  if (!a.position_known) {
    return "position unknown (the station could not place the reading)";
  }
  return "MGRS " + geo::FormatMgrsForReading(Mgrs(a)) + ", site (" +
         Number(a.x_m) + ", " + Number(a.y_m) + ") m";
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
    // An alarm of unknown position is an unlocated Feature (RFC 7946
    // § 3.2: geometry null), never a point at the site origin.
    const Json geometry = a.position_known
                              ? Json{{"type", "Point"},
                                     {"coordinates",
                                      {round7(a.lon_deg), round7(a.lat_deg),
                                       std::round(a.alt_m * 1000) / 1000}}}
                              : Json(nullptr);
    const Json feature = {{"type", "Feature"},
                          {"id", a.id},
                          {"geometry", geometry},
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
    out_ << "</ExtendedData>\n";
    // Without a position, a Placemark without geometry (KML allows it):
    // listed, never drawn at a made-up place.
    if (a.position_known) {
      out_ << "<Point><coordinates>" << Degrees(a.lon_deg) << ','
           << Degrees(a.lat_deg) << ',' << Number(a.alt_m)
           << "</coordinates></Point>";
    }
    out_ << "</Placemark>\n";
  }
  void End() override { out_ << "</Document>\n</kml>\n"; }

  static std::string Description(const storage::AlarmRecord& a) {
    return a.gas + " " + Number(a.value) + " " + a.unit + " (" + a.level +
           ", threshold " + Number(a.threshold) + ") measured by robot " +
           a.robot + " at " + FormatIso8601(a.time) + "; " + Where(a) +
           (a.acked_by.empty() ? "; not acknowledged"
                               : "; acknowledged by " + a.acked_by) +
           (mapping::FlagsTrusted(a.sensor_flags)
                ? (a.sensor_flags.empty()
                       ? ""
                       : "; sensor " + a.sensor_flags)  // Advisory only.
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
    const bool over = a.state == storage::AlarmState::kCleared;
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
                      a.level + ") " +
                      (a.position_known
                           ? "at MGRS " + geo::FormatMgrsForReading(Mgrs(a))
                           : "position unknown"))
         << "</headline>\n"
         << "    <description>" << XmlEscape(KmlWriter::Description(a))
         << "</description>\n";
    if (high && !over) {
      out_ << "    <instruction>Do not enter without breathing apparatus; "
              "leave the area upwind</instruction>\n";
    }
    // The alarm's fields under the names the rest of the API uses.
    const Json j = AlarmJson(a);
    for (const char* name :
         {"id", "gas", "value", "unit", "level", "threshold", "robot",
          "sensor_id", "source", "mgrs", "x_m", "y_m", "state", "acked_by",
          "peak_value", "cleared_at", "sensor_flags"}) {
      const auto it = j.find(name);
      if (it == j.end() || it->is_null()) continue;
      const std::string value =
          it->is_string() ? it->get<std::string>() : CsvCell(*it);
      if (value.empty()) continue;
      out_ << "    <parameter><valueName>" << XmlEscape(name)
           << "</valueName><value>" << XmlEscape(value)
           << "</value></parameter>\n";
    }
    // A 10 m circle: the reading's place with the localisation's slack. An
    // alarm of unknown position has no area (CAP 1.2: area is optional),
    // never one at the site origin.
    if (a.position_known) {
      out_ << "    <area>\n      <areaDesc>"
           << XmlEscape("Where robot " + a.robot + " measured it, MGRS " +
                        geo::FormatMgrsForReading(Mgrs(a)))
           << "</areaDesc>\n      <circle>" << Degrees(a.lat_deg) << ','
           << Degrees(a.lon_deg) << " 0.01</circle>\n    </area>\n";
    }
    out_ << "  </info>\n";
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
