// Commands to robots from issue to final state (docs/robot-link.md § 3.8):
// recorded before they are sent (never move a robot without a record of who
// asked), resent on a reconnect while young, timed out when unanswered, and
// every state change stored. Pipeline thread only; not thread-safe.
#ifndef CANARY_SERVER_CORE_COMMAND_TRACKER_H_
#define CANARY_SERVER_CORE_COMMAND_TRACKER_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "common/result.h"
#include "robot-link/protocol/messages.h"
#include "server/core/clock.h"
#include "storage/station_store.h"

namespace canary::server {

struct CommandTrackerOptions {
  // A command a connected robot has not answered after this is "timeout".
  std::chrono::seconds answer_timeout_s{10};
  // One still unanswered at a reconnect is resent if younger than this
  // (from its creation), else "timeout".
  std::chrono::seconds resend_window_s{60};
};

class CommandTracker {
 public:
  struct Hooks {
    // Puts the command on the robot's link; false when it has none (then
    // the command waits for the answer timeout or a reconnect).
    std::function<bool(const storage::CommandRecord&)> send;
    // A command's state changed (stored, or its storage failed).
    std::function<void(const storage::CommandRecord&)> changed;
    // The database refused a write (the station shows it on /api/health).
    std::function<void(const std::string& message)> storage_failed;
  };

  // 'store' and 'clock' outlive the tracker.
  CommandTracker(CommandTrackerOptions options, storage::StationStore* store,
                 const Clock* clock, Hooks hooks);

  // Records 'args' for 'robot' as issued by 'issued_by', then sends it.
  // Error "storage_error" when it could not be recorded: then it is not
  // sent either.
  Result<storage::CommandRecord> Issue(const std::string& robot,
                                       const robot_link::CommandArgs& args,
                                       const std::string& issued_by);

  // A robot's report on one of its commands. A command the tracker no
  // longer holds is looked up in the database (a resend, or a command from
  // before a station restart). Error "unknown_command" for a command never
  // sent to this robot. A final state stays final, except that the robot's
  // own final word replaces the station's "timeout".
  std::optional<Error> Report(const std::string& robot,
                              const robot_link::CommandStateReport& report);

  // The robot's link came back: its unanswered commands are resent, or
  // time out when older than resend_window_s.
  void Reconnected(const std::string& robot);

  // Times out unanswered commands: after answer_timeout_s from their send
  // on a connected robot, after resend_window_s from creation for any.
  void Expire(const std::function<bool(const std::string& robot)>& connected);

  // Commands not in a final state.
  std::size_t active() const { return active_.size(); }
  uint64_t sent() const { return sent_; }

 private:
  struct Active {
    storage::CommandRecord record;
    std::optional<std::chrono::steady_clock::time_point> sent;
  };
  void Send(Active& a);
  void SetState(storage::CommandRecord& c, robot_link::CommandState state,
                const std::string& message, std::optional<double> progress_pct);

  const CommandTrackerOptions options_;
  storage::StationStore* const store_;
  const Clock* const clock_;
  const Hooks hooks_;
  std::map<int64_t, Active> active_;
  uint64_t sent_ = 0;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_COMMAND_TRACKER_H_
