// Numeric CSV tables with a header, for calibration rigs' exports and
// reference instruments' logs: comma-separated, the first line that is not
// blank or a '#' comment names the columns (any case). Cells are numbers;
// a column whose first name is "time" may also hold ISO 8601 UTC times
// ("2026-12-22T10:04:05Z"), read as Unix seconds. Read from a stream, so
// tests run in memory.
#ifndef CANARY_MAPPING_GAS_CSV_TABLE_H_
#define CANARY_MAPPING_GAS_CSV_TABLE_H_

#include <cstddef>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

struct CsvColumn {
  std::vector<std::string_view> names;  // Accepted spellings, lower case.
  bool required = true;
};

struct CsvTable {
  // Per wanted column, in the order asked: whether the file has it, and its
  // values (NaN for an optional column's empty or absent cells).
  std::vector<bool> present;
  std::vector<std::vector<double>> values;
  std::size_t rows = 0;
};

// The first bad line fails the whole table ("bad_csv", with its line
// number and why): a missing required column, a wrong number of cells, a
// cell that is not a finite number (or, in a time column, an ISO 8601
// time), or an empty required cell. Fails without rows, or beyond
// max_rows. Other columns are ignored.
Result<CsvTable> ReadCsvTable(std::istream& in,
                              const std::vector<CsvColumn>& wanted,
                              std::size_t max_rows = 10'000'000);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_CSV_TABLE_H_
