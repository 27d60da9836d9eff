#include "mapping/gas/gas_reading_file.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>

namespace canary::mapping {
namespace {

Unexpected LineError(int line_no, const std::string& what) {
  return MakeError("bad_gas_readings",
                   "line " + std::to_string(line_no) + ": " + what);
}

}  // namespace

Result<GasReadingColumns> ParseGasReadingColumns(std::string_view name) {
  GasReadingColumns c;
  if (name == "xyv") return c;
  if (name == "xyvt") {
    c.has_time = true;
    return c;
  }
  if (name == "xyzv") {
    c.has_z = true;
    return c;
  }
  if (name == "xyzvt") {
    c.has_z = true;
    c.has_time = true;
    return c;
  }
  return MakeError("bad_columns",
                   "columns must be xyv, xyvt, xyzv or xyzvt, not '" +
                       std::string(name) + "'");
}

Result<GasReadingFile> ReadGasReadings(std::istream& in,
                                       const GasReadingColumns* columns) {
  GasReadingFile out;
  std::optional<GasReadingColumns> cols;
  if (columns != nullptr) cols = *columns;
  std::string line;
  int line_no = 0;
  std::vector<double> f;
  while (std::getline(in, line)) {
    ++line_no;
    std::size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    f.clear();
    const char* p = line.c_str() + start;
    while (*p != '\0') {
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(p, &end);
      if (end == p) {
        return LineError(line_no, "field " + std::to_string(f.size() + 1) +
                                      " is not a number");
      }
      if (!std::isfinite(v) || errno == ERANGE) {
        return LineError(line_no, "field " + std::to_string(f.size() + 1) +
                                      " is not finite");
      }
      if (*end != '\0' && *end != ' ' && *end != '\t' && *end != '\r') {
        return LineError(line_no, "field " + std::to_string(f.size() + 1) +
                                      " is not a number");
      }
      f.push_back(v);
      p = end;
      while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
    }
    if (!cols) {
      if (f.size() == 3) {
        cols = GasReadingColumns{};
      } else if (f.size() == 5) {
        cols = GasReadingColumns{true, true};
      } else if (f.size() == 4) {
        return LineError(line_no,
                         "4 fields could be x y value t or x y z value; "
                         "say which with the columns");
      } else {
        return LineError(line_no, std::to_string(f.size()) +
                                      " fields; expected x y [z] value [t]");
      }
      out.has_time = cols->has_time;
    }
    if (static_cast<int>(f.size()) != cols->count()) {
      return LineError(line_no, std::to_string(f.size()) +
                                    " fields where the columns have " +
                                    std::to_string(cols->count()));
    }
    GasReading r;
    std::size_t i = 0;
    r.x_m = f[i++];
    r.y_m = f[i++];
    if (cols->has_z) out.z_m.push_back(f[i++]);
    r.value = f[i++];
    r.time_s =
        cols->has_time ? f[i++] : static_cast<double>(out.readings.size());
    if (r.value < 0) {
      return LineError(line_no,
                       "negative concentration " + std::to_string(r.value));
    }
    out.readings.push_back(r);
  }
  if (out.readings.empty()) {
    return MakeError("bad_gas_readings", "no readings in the file");
  }
  return out;
}

}  // namespace canary::mapping
