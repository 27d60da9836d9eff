// Wire format of robot link protocol 1 (docs/robot-link.md). Decoding trusts
// nothing: every field is type- and range-checked, a failure names the field,
// and nothing is returned half-decoded. Never throws.
#ifndef CANARY_ROBOT_LINK_PROTOCOL_CODEC_H_
#define CANARY_ROBOT_LINK_PROTOCOL_CODEC_H_

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include "common/result.h"
#include "robot-link/protocol/messages.h"

namespace canary::robot_link {

inline constexpr std::size_t kMaxMessageBytes = 256 * 1024;  // Text frames.
inline constexpr std::size_t kMaxBinaryFrameBytes = 4 * 1024 * 1024;
inline constexpr std::size_t kMaxBinaryHeaderBytes = 64 * 1024;
inline constexpr std::size_t kMaxLaserBeams = 8192;
inline constexpr std::size_t kMaxSensors = 64;
inline constexpr std::size_t kMaxPathPoints = 1000;
inline constexpr std::size_t kMaxCloudPoints =
    kMaxBinaryFrameBytes / (3 * sizeof(float));
inline constexpr char kBinaryMagic[4] = {'C', 'N', 'R', 'Y'};

// What a frame said about itself, read before (and whatever else is wrong
// with it): for the error frame's seq and for whether refusing it decides
// its seq (docs/robot-link.md § 3.7, § 8).
struct FrameFacts {
  // Its "seq" when that is an integer 0 .. 2^53-1; nullopt otherwise.
  std::optional<uint64_t> seq;
  std::string robot;  // Its "robot" when a valid robot id; else "".
  std::string type;   // Its "type" when a string of 1..32; else "".
  // Its data's "sensor_id" (or "camera_id") when a string of 1..32, to
  // name the sensor whose message is refused.
  std::string sensor_id;
  // The envelope is whole and valid (version 1, robot, seq >= 1, stamp,
  // data), and the type is a known sequenced one: a refusal of its payload
  // decides seq, so the ack covers it. False for every other failure (an
  // unreadable or unsequenced frame, an unknown type, another version), so
  // a broken frame can never make the station skip messages.
  bool decides_seq = false;
};

// Error codes Decode returns (Error::code): "too_large", "bad_json",
// "bad_envelope", "unsupported_version", "unknown_type", "bad_field".
// NaN, Infinity and numbers beyond a double's range are not JSON; they are
// refused as "bad_field" (or "bad_envelope" in the envelope) naming the
// field that carried them, not as "bad_json". '*facts' (if given) is
// filled on success and failure alike.
// Binary-only types (stereo_frame, point_cloud) are unknown in a text frame.
Result<RobotMessage> Decode(std::string_view text, FrameFacts* facts = nullptr);
// Decodes a binary frame (magic, header length, header envelope, blob).
// Adds the code "bad_binary" for a malformed frame.
Result<RobotMessage> DecodeBinary(std::string_view bytes,
                                  FrameFacts* facts = nullptr);

// The sensor types of a hello this station knows (docs/robot-link.md
// § 5.1); a hello may list others.
bool IsKnownSensorType(std::string_view type);
// Whether a message of 'type' is sequenced, for a type this station knows;
// nullopt for an unknown type.
std::optional<bool> IsSequencedType(std::string_view type);

// Encodes 'message': JSON text for text types, the binary layout for
// stereo_frame and point_cloud (IsBinary). Non-finite laser ranges become
// null. Used by robot-side clients and tests.
std::string Encode(const RobotMessage& message);
bool IsBinary(const Payload& payload);

// Kept in the client's outbox until acknowledged, resent after reconnects
// (gas, warning, command_state).
bool IsReliable(const Payload& payload);
// Outside the sequence (seq 0, never acknowledged): hello, heartbeat,
// time_reply.
bool IsSequenced(const Payload& payload);
// For bulk messages: messages with the same key replace each other under
// backpressure (type and sensor).
std::string BulkKey(const Payload& payload);

std::string_view TypeName(const Payload& payload);
bool IsValidRobotId(std::string_view id);
std::string_view RobotModeName(RobotMode mode);
using canary::CommandStateName;
using canary::IsFinal;
using canary::ParseCommandState;
std::string_view CommandName(const CommandArgs& args);

// --- Station -> robot ---
struct Welcome {
  std::string version;
  std::string robot;
  uint64_t last_seq = 0;
  Time server_time{};
};
struct Ack {
  uint64_t seq = 0;
};
struct ErrorFrame {
  Error error;
  std::optional<uint64_t> seq;
};
struct TimeSync {
  double t1_s = 0;
};
using StationFrame = std::variant<Welcome, Ack, ErrorFrame, TimeSync, Command>;

std::string EncodeWelcome(const Welcome& welcome);
// 'seq' is the offending message's sequence number when it could be read.
std::string EncodeError(const Error& error, std::optional<uint64_t> seq);
// "Everything up to and including 'seq' is decided", cumulative.
std::string EncodeAck(uint64_t seq);
std::string EncodeTimeSync(double t1_s);
std::string EncodeCommand(const Command& command);
// Decodes any station frame (for robot-side clients); validates commands as
// strictly as the station validates robot messages.
Result<StationFrame> DecodeStationFrame(std::string_view text);

// The args of 'command' ("go_to_pose", ...) from JSON text (an object), as
// an operator's request carries them. Code "bad_command" or "bad_field".
Result<CommandArgs> DecodeCommandArgs(std::string_view command,
                                      std::string_view args_json);
// The args as JSON text, the form DecodeCommandArgs reads.
std::string EncodeCommandArgs(const CommandArgs& args);

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_PROTOCOL_CODEC_H_
