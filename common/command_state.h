// The states of a station command, from issue to its final answer. One enum
// for the robot link (a robot reports them), the database (a command's row)
// and the server (its tracker and mission control); names only at the edges:
// the wire, the row and the JSON.
#ifndef CANARY_COMMON_COMMAND_STATE_H_
#define CANARY_COMMON_COMMAND_STATE_H_

#include <optional>
#include <string_view>

namespace canary {

enum class CommandState {
  kAccepted,
  kRejected,
  kRunning,
  kDone,
  kFailed,
  kCancelled,
  kTimeout,  // Station-side only: the robot never answered.
  kSent,     // Station-side only: sent, no answer yet.
};

// "accepted", "rejected", "running", "done", "failed", "cancelled",
// "timeout", "sent" (docs/robot-link.md, the commands table).
std::string_view CommandStateName(CommandState state);
// The state of a name above; nullopt for anything else.
std::optional<CommandState> ParseCommandState(std::string_view name);
// Whether a command in this state can no longer change: rejected, done,
// failed, cancelled, timeout.
bool IsFinal(CommandState state);

}  // namespace canary

#endif  // CANARY_COMMON_COMMAND_STATE_H_
