#include "common/logging.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>

#include "common/time.h"

namespace canary {
namespace {
std::atomic<LogLevel> min_level{LogLevel::kInfo};
std::mutex log_mutex;

const char* LevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "DEBUG";
    case LogLevel::kInfo:
      return "INFO ";
    case LogLevel::kWarning:
      return "WARN ";
    case LogLevel::kError:
      return "ERROR";
  }
  return "?";
}
}  // namespace

void SetMinLogLevel(LogLevel level) { min_level = level; }

void LogLine(LogLevel level, const std::string& message) {
  if (level < min_level.load()) return;
  const Time now = std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
  const std::string line =
      FormatIso8601(now) + " " + LevelName(level) + " " + message + "\n";
  std::lock_guard<std::mutex> lock(log_mutex);
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
}

}  // namespace canary
