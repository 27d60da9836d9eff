#include "common/geo/mgrs.h"

#include <GeographicLib/MGRS.hpp>
#include <GeographicLib/UTMUPS.hpp>
#include <cctype>
#include <cmath>
#include <exception>

namespace canary::geo {

Result<std::string> ToMgrs(double lat_deg, double lon_deg,
                           int precision_digits) {
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg) || lat_deg < -90 ||
      lat_deg > 90 || lon_deg < -180 || lon_deg > 180) {
    return MakeError("bad_position", "latitude/longitude out of range");
  }
  if (precision_digits < 0 || precision_digits > 5) {
    return MakeError("bad_precision", "MGRS precision must be 0..5 digits");
  }
  // GeographicLib reports its own range errors by exception; none may
  // escape into the station.
  try {
    int zone = 0;
    bool northp = false;
    double x = 0, y = 0;
    GeographicLib::UTMUPS::Forward(lat_deg, lon_deg, zone, northp, x, y);
    std::string mgrs;
    GeographicLib::MGRS::Forward(zone, northp, x, y, lat_deg, precision_digits,
                                 mgrs);
    return mgrs;
  } catch (const std::exception& e) {
    return MakeError("bad_position", e.what());
  }
}

Result<MgrsSquare> FromMgrs(std::string_view text) {
  std::string mgrs;
  for (char c : text) {
    if (c == ' ') continue;
    if (!std::isalnum(static_cast<unsigned char>(c))) {
      return MakeError("bad_mgrs", "MGRS references are letters and digits");
    }
    mgrs.push_back(
        static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
  }
  if (mgrs.empty() || mgrs.size() > 20) {
    return MakeError("bad_mgrs", "empty or too long MGRS reference");
  }
  try {
    int zone = 0, prec = 0;
    bool northp = false;
    double x = 0, y = 0;
    // centerp: the square's centre, not its south-west corner.
    GeographicLib::MGRS::Reverse(mgrs, zone, northp, x, y, prec, true);
    MgrsSquare out;
    GeographicLib::UTMUPS::Reverse(zone, northp, x, y, out.lat_deg,
                                   out.lon_deg);
    out.precision_digits = prec;
    return out;
  } catch (const std::exception& e) {
    return MakeError("bad_mgrs", e.what());
  }
}

std::string FormatMgrsForReading(std::string_view mgrs) {
  // Zone digits and band letter, then two square letters, then the digits
  // split in half (easting, northing). UPS references have no zone digits.
  std::size_t i = 0;
  while (i < mgrs.size() && std::isdigit(static_cast<unsigned char>(mgrs[i])))
    ++i;
  const std::size_t gzd = i + 1;  // Through the band letter.
  if (gzd + 2 > mgrs.size()) return std::string(mgrs);
  std::string out(mgrs.substr(0, gzd));
  out += " ";
  out += mgrs.substr(gzd, 2);
  const std::string_view digits = mgrs.substr(gzd + 2);
  if (!digits.empty()) {
    const std::size_t half = digits.size() / 2;
    out += " ";
    out += digits.substr(0, half);
    out += " ";
    out += digits.substr(half);
  }
  return out;
}

}  // namespace canary::geo
