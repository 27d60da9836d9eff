// Rounding for what people read (JSON, CSV): values to a number of decimal
// places, so a dashboard shows 1.25 %vol, not 1.2499999999999998.
#ifndef CANARY_COMMON_ROUNDING_H_
#define CANARY_COMMON_ROUNDING_H_

#include <cmath>

namespace canary {

// 'v' to 'places' decimal places (half away from zero).
inline double RoundToPlaces(double v, double places) {
  const double f = std::pow(10.0, places);
  return std::round(v * f) / f;
}

}  // namespace canary

#endif  // CANARY_COMMON_ROUNDING_H_
