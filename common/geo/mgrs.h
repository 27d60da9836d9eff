// Military Grid Reference System references, as search-and-rescue teams
// read positions off their maps (GeographicLib's MGRS and UTM/UPS).
#ifndef CANARY_COMMON_GEO_MGRS_H_
#define CANARY_COMMON_GEO_MGRS_H_

#include <string>
#include <string_view>

#include "common/geo/local_frame.h"
#include "common/result.h"

namespace canary::geo {

// The MGRS reference of a WGS84 position, e.g. "33UUS6860237012" at 1 m
// (precision_digits 5 per easting and northing; 0..5: 0 is the 100 km
// square, 4 is 10 m). UPS letters near the poles. Fails on a non-finite or
// out-of-range position or precision.
Result<std::string> ToMgrs(double lat_deg, double lon_deg,
                           int precision_digits = 5);

// The centre of the square an MGRS reference names (spaces allowed), and
// its precision in digits. Fails on a malformed reference.
struct MgrsSquare {
  double lat_deg = 0;
  double lon_deg = 0;
  int precision_digits = 0;
};
Result<MgrsSquare> FromMgrs(std::string_view mgrs);

// "33U US 68602 37012": the reference grouped as printed on maps.
std::string FormatMgrsForReading(std::string_view mgrs);

}  // namespace canary::geo

#endif  // CANARY_COMMON_GEO_MGRS_H_
