#include "common/time.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace canary {

Time FromUnixSeconds(double unix_s) {
  // Beyond +-292 years from 1970 int64 nanoseconds overflow; NaN has no
  // time. Callers validate ranges; this only keeps the conversion defined.
  if (!std::isfinite(unix_s)) unix_s = 0;
  unix_s = std::clamp(unix_s, -9.0e9, 9.0e9);
  // Whole and fractional seconds apart: a double holds ~16 digits, not the 19
  // of epoch nanoseconds.
  const double whole = std::floor(unix_s);
  const int64_t ns = static_cast<int64_t>(whole) * 1'000'000'000 +
                     static_cast<int64_t>(std::llround((unix_s - whole) * 1e9));
  return Time(std::chrono::nanoseconds(ns));
}

double ToUnixSeconds(Time t) {
  // Whole seconds plus the fraction, each exact before the one rounding:
  // ns * 1e-9 would round twice (1e-9 is not a double), so a stamp would
  // drift by a unit in the last place each time it is decoded and
  // re-encoded.
  const int64_t ns = t.time_since_epoch().count();
  int64_t whole = ns / 1'000'000'000;
  int64_t frac = ns % 1'000'000'000;
  if (frac < 0) {
    frac += 1'000'000'000;
    whole -= 1;
  }
  return static_cast<double>(whole) + static_cast<double>(frac) / 1e9;
}

std::string FormatIso8601(Time t) {
  using namespace std::chrono;
  const auto secs = floor<seconds>(t);
  const auto ms = duration_cast<milliseconds>(t - secs).count();
  const std::time_t tt =
      static_cast<std::time_t>(secs.time_since_epoch().count());
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ",
                tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

std::optional<Time> ParseIso8601(std::string_view text) {
  // The exact shape first: sscanf alone would take "…Zjunk", " 2026-…",
  // "+2026-…" or seconds written as "4e1".
  const auto digits = [&](std::size_t from, std::size_t n) {
    for (std::size_t i = from; i < from + n; ++i)
      if (i >= text.size() || text[i] < '0' || text[i] > '9') return false;
    return true;
  };
  if (text.size() < 20 || !digits(0, 4) || text[4] != '-' || !digits(5, 2) ||
      text[7] != '-' || !digits(8, 2) || text[10] != 'T' || !digits(11, 2) ||
      text[13] != ':' || !digits(14, 2) || text[16] != ':' || !digits(17, 2) ||
      text.back() != 'Z') {
    return std::nullopt;
  }
  if (text.size() > 20) {
    const std::size_t fraction = text.size() - 21;  // Between '.' and 'Z'.
    if (text[19] != '.' || fraction < 1 || fraction > 9 ||
        !digits(20, fraction))
      return std::nullopt;
  }
  std::string s(text);
  int y, mo, d, h, mi;
  double sec;
  char z = 0;
  if (std::sscanf(s.c_str(), "%4d-%2d-%2dT%2d:%2d:%lf%c", &y, &mo, &d, &h, &mi,
                  &sec, &z) != 7 ||
      z != 'Z' || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 ||
      sec < 0 || sec >= 61) {
    return std::nullopt;
  }
  std::tm tm{};
  tm.tm_year = y - 1900;
  tm.tm_mon = mo - 1;
  tm.tm_mday = d;
  tm.tm_hour = h;
  tm.tm_min = mi;
  const std::time_t whole = timegm(&tm);
  return Time(std::chrono::seconds(whole)) +
         std::chrono::nanoseconds(
             static_cast<int64_t>(std::llround(sec * 1e9)));
}

}  // namespace canary
