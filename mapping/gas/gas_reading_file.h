// Text files of localized gas readings, one per line, for canary-gasmap:
// whitespace-separated numbers in the order the columns say, "x y value"
// (3 numbers), "x y value t", "x y z value" or "x y z value t"; metres in
// the site frame, the value in the file's unit, t in seconds. Blank lines
// and lines starting with '#' are skipped.
#ifndef CANARY_MAPPING_GAS_GAS_READING_FILE_H_
#define CANARY_MAPPING_GAS_GAS_READING_FILE_H_

#include <istream>
#include <string_view>
#include <vector>

#include "common/result.h"
#include "mapping/gas/kernel_dmv.h"

namespace canary::mapping {

struct GasReadingColumns {
  bool has_z = false;
  bool has_time = false;
  int count() const { return 3 + (has_z ? 1 : 0) + (has_time ? 1 : 0); }
};

// "xyv", "xyvt", "xyzv" or "xyzvt".
Result<GasReadingColumns> ParseGasReadingColumns(std::string_view name);

struct GasReadingFile {
  std::vector<GasReading> readings;
  std::vector<double> z_m;  // Per reading when the file has z, else empty.
  bool has_time = false;    // Without it, time_s is the reading's index.
};

// Reads every line; the first bad one fails the whole file with its line
// number: a wrong number of fields, a field that is not a number, a
// non-finite number, or a negative value (a concentration cannot be). With
// no columns given, 3 fields mean "xyv" and 5 "xyzvt"; 4 are ambiguous and
// fail unless the columns are given. Fails on a file without readings.
Result<GasReadingFile> ReadGasReadings(
    std::istream& in, const GasReadingColumns* columns = nullptr);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_GAS_READING_FILE_H_
