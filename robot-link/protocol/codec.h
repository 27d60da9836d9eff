// JSON wire format of robot link v0. Decoding trusts nothing: every field is
// type- and range-checked, and a failure names the field. Never throws.
#ifndef CANARY_ROBOT_LINK_PROTOCOL_CODEC_H_
#define CANARY_ROBOT_LINK_PROTOCOL_CODEC_H_

#include <cstddef>
#include <string>
#include <string_view>

#include "common/result.h"
#include "robot-link/protocol/messages.h"

namespace canary::robot_link {

inline constexpr std::size_t kMaxMessageBytes = 256 * 1024;
inline constexpr std::size_t kMaxLaserBeams = 8192;
inline constexpr std::size_t kMaxSensors = 64;

// Error codes Decode returns (Error::code): "too_large", "bad_json",
// "bad_envelope", "unsupported_version", "unknown_type", "bad_field".
// When the envelope is valid but the payload is not, '*envelope_out' (if
// given) receives the envelope, so the error can name the message's seq.
Result<RobotMessage> Decode(std::string_view text,
                            Envelope* envelope_out = nullptr);

// Encodes 'message' (used by robot-side clients and tests). Non-finite laser
// ranges become null.
std::string Encode(const RobotMessage& message);

// Station-to-robot frames.
std::string EncodeWelcome(std::string_view station_version);
// 'seq' is the offending message's sequence number when it could be read.
std::string EncodeError(const Error& error, std::optional<uint64_t> seq);

// "Everything up to and including 'seq' is processed", cumulative.
std::string EncodeAck(uint64_t seq);
// The seq of an ack frame, or nullopt for any other frame.
std::optional<uint64_t> DecodeAck(std::string_view frame);
// Messages the client keeps until acknowledged and sends again after a
// reconnect (gas readings); bulk data (scans, poses) is not kept.
bool IsReliable(const Payload& payload);

std::string_view TypeName(const Payload& payload);
bool IsValidRobotId(std::string_view id);

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_PROTOCOL_CODEC_H_
