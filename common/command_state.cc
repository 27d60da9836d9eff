#include "common/command_state.h"

#include <iterator>

namespace canary {

namespace {

constexpr std::string_view kNames[] = {"accepted", "rejected", "running",
                                       "done",     "failed",   "cancelled",
                                       "timeout",  "sent"};
static_assert(std::size(kNames) == static_cast<int>(CommandState::kSent) + 1);

}  // namespace

std::string_view CommandStateName(CommandState state) {
  return kNames[static_cast<int>(state)];
}

std::optional<CommandState> ParseCommandState(std::string_view name) {
  for (int s = 0; s < static_cast<int>(std::size(kNames)); ++s) {
    if (kNames[s] == name) return static_cast<CommandState>(s);
  }
  return std::nullopt;
}

bool IsFinal(CommandState state) {
  switch (state) {
    case CommandState::kRejected:
    case CommandState::kDone:
    case CommandState::kFailed:
    case CommandState::kCancelled:
    case CommandState::kTimeout:
      return true;
    case CommandState::kAccepted:
    case CommandState::kRunning:
    case CommandState::kSent:
      return false;
  }
  return false;
}

}  // namespace canary
