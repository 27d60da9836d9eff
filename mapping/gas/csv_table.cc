#include "mapping/gas/csv_table.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>

#include "common/time.h"

namespace canary::mapping {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) {
    s.remove_prefix(1);
  }
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) {
    s.remove_suffix(1);
  }
  // A quoted cell: "value".
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') {
    s = s.substr(1, s.size() - 2);
  }
  return s;
}

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> out;
  while (true) {
    const size_t comma = line.find(',');
    out.push_back(Trim(line.substr(0, comma)));
    if (comma == std::string_view::npos) break;
    line.remove_prefix(comma + 1);
  }
  return out;
}

std::optional<double> Number(std::string_view cell) {
  double v = 0;
  const auto* end = cell.data() + cell.size();
  // from_chars refuses a leading '+'.
  const auto* start = cell.data() + (cell.starts_with('+') ? 1 : 0);
  const auto [ptr, ec] = std::from_chars(start, end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

}  // namespace

Result<CsvTable> ReadCsvTable(std::istream& in,
                              const std::vector<CsvColumn>& wanted,
                              std::size_t max_rows) {
  CsvTable table;
  table.present.assign(wanted.size(), false);
  table.values.assign(wanted.size(), {});
  std::vector<int> cell_of(wanted.size(), -1);  // Per wanted column.
  size_t header_cells = 0;
  bool have_header = false;
  std::string line;
  size_t number = 0;
  auto bad = [&](const std::string& why) {
    return MakeError("bad_csv", "line " + std::to_string(number) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string_view trimmed = Trim(line);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    const auto cells = Split(line);
    if (!have_header) {
      have_header = true;
      header_cells = cells.size();
      for (size_t w = 0; w < wanted.size(); ++w) {
        for (size_t c = 0; c < cells.size() && cell_of[w] < 0; ++c) {
          std::string name(cells[c]);
          std::transform(name.begin(), name.end(), name.begin(),
                         [](unsigned char ch) { return std::tolower(ch); });
          for (std::string_view accepted : wanted[w].names) {
            if (name == accepted) cell_of[w] = static_cast<int>(c);
          }
        }
        table.present[w] = cell_of[w] >= 0;
        if (!table.present[w] && wanted[w].required) {
          return bad("no column named " + std::string(wanted[w].names[0]) +
                     " in the header");
        }
      }
      continue;
    }
    if (cells.size() != header_cells) {
      return bad(std::to_string(cells.size()) + " cells; the header has " +
                 std::to_string(header_cells));
    }
    if (table.rows >= max_rows) {
      return bad("more than " + std::to_string(max_rows) + " rows");
    }
    for (size_t w = 0; w < wanted.size(); ++w) {
      if (cell_of[w] < 0) {
        table.values[w].push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      const std::string_view cell = cells[static_cast<size_t>(cell_of[w])];
      const std::string name(wanted[w].names[0]);
      if (cell.empty()) {
        if (wanted[w].required) return bad("the " + name + " cell is empty");
        table.values[w].push_back(std::numeric_limits<double>::quiet_NaN());
        continue;
      }
      std::optional<double> v = Number(cell);
      if (!v && name == "time") {
        if (const auto t = ParseIso8601(cell)) v = ToUnixSeconds(*t);
      }
      if (!v) {
        return bad("'" + std::string(cell) + "' in " + name +
                   (name == "time" ? " is neither a number nor an ISO 8601 time"
                                   : " is not a finite number"));
      }
      table.values[w].push_back(*v);
    }
    table.rows++;
  }
  if (!have_header) return MakeError("bad_csv", "the file is empty");
  if (table.rows == 0) return MakeError("bad_csv", "the file has no rows");
  return table;
}

}  // namespace canary::mapping
