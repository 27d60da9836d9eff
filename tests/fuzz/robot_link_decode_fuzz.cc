// Fuzzes the robot-link decoder: any bytes must give a message or an error,
// never a crash, a hang or undefined behaviour; a decoded message must encode
// and decode again to the same type.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "robot-link/protocol/codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto decoded = canary::robot_link::Decode(text);
  if (!decoded) {
    if (decoded.error().code.empty()) std::abort();
    // The error frame for it must be encodable whatever the message says.
    (void)canary::robot_link::EncodeError(decoded.error(), std::nullopt);
    return 0;
  }
  auto again = canary::robot_link::Decode(canary::robot_link::Encode(*decoded));
  if (!again || again->payload.index() != decoded->payload.index()) std::abort();
  return 0;
}
