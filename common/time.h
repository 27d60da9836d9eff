// Time as used across Canary: UTC nanoseconds since the Unix epoch. Robot
// messages carry their own stamps (simulated or real), so nothing below the
// server asks the clock.
#ifndef CANARY_COMMON_TIME_H_
#define CANARY_COMMON_TIME_H_

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace canary {

using Time = std::chrono::sys_time<std::chrono::nanoseconds>;

// Seconds since the epoch (the wire format) to Time and back.
Time FromUnixSeconds(double unix_s);
double ToUnixSeconds(Time t);

// Nanoseconds since the epoch (how the database keeps times) and back.
inline int64_t ToUnixNanoseconds(Time t) {
  return t.time_since_epoch().count();
}
inline Time FromUnixNanoseconds(int64_t ns) {
  return Time(std::chrono::nanoseconds(ns));
}

// "2026-12-12T05:09:40.123Z": ISO 8601 in UTC with milliseconds.
std::string FormatIso8601(Time t);
// Parses the form FormatIso8601 writes (fraction optional, 'Z' required).
std::optional<Time> ParseIso8601(std::string_view text);

}  // namespace canary

#endif  // CANARY_COMMON_TIME_H_
