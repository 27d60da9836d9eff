// Fuzzes the station's robot-link decoders, for text frames (Decode) and
// binary frames (DecodeBinary, "CNRY" + header length + JSON header + blob).
// Every input goes to both: a stray byte string must be refused by either,
// and the magic and the JSON syntax decide which one gets far. Invariants:
// no crash, hang or undefined behaviour; a refusal carries a code; a decoded
// message re-encodes (Encode) to bytes that decode again and encode to the
// same bytes (round-trip stability).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "robot-link/protocol/codec.h"
#include "tests/fuzz/fuzz_check.h"

namespace {

using namespace canary::robot_link;
using canary::fuzz::Fail;

void Check(std::string_view bytes, bool binary) {
  FrameFacts facts;
  auto decoded = binary ? DecodeBinary(bytes, &facts) : Decode(bytes, &facts);
  if (!decoded) {
    if (decoded.error().code.empty()) Fail("error without a code", bytes);
    // Only a payload refusal under a whole envelope may decide a seq.
    if (facts.decides_seq &&
        (!facts.seq || *facts.seq == 0 || facts.robot.empty() ||
         decoded.error().code == "bad_json" ||
         decoded.error().code == "unsupported_version" ||
         decoded.error().code == "unknown_type" ||
         decoded.error().code == "too_large")) {
      Fail("a refusal that must not decide its seq does", bytes);
    }
    // The error frame for it must be encodable whatever the message says.
    (void)EncodeError(decoded.error(), facts.seq);
    return;
  }
  const RobotMessage& m = *decoded;
  if (IsBinary(m.payload) != binary)
    Fail(binary ? "DecodeBinary returned a text type"
                : "Decode returned a binary type",
         bytes);
  if (facts.seq != m.envelope.seq || facts.type != m.envelope.type ||
      facts.robot != m.envelope.robot)
    Fail("the frame's facts differ from the decoded envelope", bytes);
  const std::string once = Encode(m);
  auto again = binary ? DecodeBinary(once) : Decode(once);
  if (!again) {
    const std::string why = again.error().code + ": " + again.error().message;
    Fail("the re-encoded message does not decode", once, why);
  }
  if (again->payload.index() != m.payload.index())
    Fail("the re-encoded message decodes to another type", once);
  const std::string twice = Encode(*again);
  if (twice != once)
    Fail("encode(decode(encode(x))) != encode(x)", once, twice);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  Check(bytes, /*binary=*/false);
  Check(bytes, /*binary=*/true);
  return 0;
}
