// Fuzzes the robot side's decoders of station frames (DecodeStationFrame:
// welcome, ack, error, time_sync, command with its args) and of operators'
// command args (DecodeCommandArgs). An input is a station frame; if it has a
// newline, the text before it is also taken as a command name and the rest
// as its args JSON ("go_to_pose\n{...}"). Invariants: no crash, hang or
// undefined behaviour; a refusal carries a code; what decodes re-encodes to
// bytes that decode again and encode to the same bytes.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>

#include "robot-link/protocol/codec.h"
#include "tests/fuzz/fuzz_check.h"

namespace {

using namespace canary::robot_link;
using canary::fuzz::Fail;

std::string EncodeStationFrame(const StationFrame& frame) {
  return std::visit(
      [](const auto& f) -> std::string {
        using T = std::decay_t<decltype(f)>;
        if constexpr (std::is_same_v<T, Welcome>) return EncodeWelcome(f);
        if constexpr (std::is_same_v<T, Ack>) return EncodeAck(f.seq);
        if constexpr (std::is_same_v<T, ErrorFrame>)
          return EncodeError(f.error, f.seq);
        if constexpr (std::is_same_v<T, TimeSync>)
          return EncodeTimeSync(f.t1_s);
        if constexpr (std::is_same_v<T, Command>) return EncodeCommand(f);
      },
      frame);
}

void CheckStationFrame(std::string_view text) {
  auto frame = DecodeStationFrame(text);
  if (!frame) {
    if (frame.error().code.empty()) Fail("error without a code", text);
    return;
  }
  const std::string once = EncodeStationFrame(*frame);
  auto again = DecodeStationFrame(once);
  if (!again) {
    const std::string why = again.error().code + ": " + again.error().message;
    Fail("the re-encoded station frame does not decode", once, why);
  }
  if (again->index() != frame->index())
    Fail("the re-encoded station frame decodes to another type", once);
  const std::string twice = EncodeStationFrame(*again);
  if (twice != once)
    Fail("encode(decode(encode(x))) != encode(x)", once, twice);
}

void CheckCommandArgs(std::string_view command, std::string_view json) {
  auto args = DecodeCommandArgs(command, json);
  if (!args) {
    if (args.error().code.empty()) Fail("error without a code", json);
    return;
  }
  if (CommandName(*args) != command)
    Fail("args decoded as another command", command, CommandName(*args));
  const std::string once = EncodeCommandArgs(*args);
  auto again = DecodeCommandArgs(command, once);
  if (!again) {
    const std::string why = again.error().code + ": " + again.error().message;
    Fail("the re-encoded args do not decode", once, why);
  }
  const std::string twice = EncodeCommandArgs(*again);
  if (twice != once)
    Fail("encode(decode(encode(x))) != encode(x)", once, twice);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  CheckStationFrame(text);
  if (const auto nl = text.find('\n'); nl != std::string_view::npos)
    CheckCommandArgs(text.substr(0, nl), text.substr(nl + 1));
  return 0;
}
