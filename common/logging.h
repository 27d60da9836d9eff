// One line per significant event: "2026-12-12T05:09:40.123Z INFO  message".
// Thread-safe; writes to stderr so stdout stays free for tool output.
#ifndef CANARY_COMMON_LOGGING_H_
#define CANARY_COMMON_LOGGING_H_

#include <sstream>
#include <string>

namespace canary {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

void SetMinLogLevel(LogLevel level);
void LogLine(LogLevel level, const std::string& message);

namespace internal {
class LogMessage {
 public:
  explicit LogMessage(LogLevel level) : level_(level) {}
  ~LogMessage() { LogLine(level_, stream_.str()); }
  LogMessage(const LogMessage&) = delete;
  LogMessage& operator=(const LogMessage&) = delete;
  std::ostream& stream() { return stream_; }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};
}  // namespace internal

}  // namespace canary

#define CANARY_LOG(level) \
  ::canary::internal::LogMessage(::canary::LogLevel::k##level).stream()

#endif  // CANARY_COMMON_LOGGING_H_
