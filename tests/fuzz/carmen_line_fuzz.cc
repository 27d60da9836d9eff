// Fuzzes the CARMEN log line parser (canary-replay reads untrusted files).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "mapping/sensor/carmen_log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)canary::mapping::ParseCarmenLine(
      std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
