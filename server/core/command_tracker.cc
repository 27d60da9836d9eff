#include "server/core/command_tracker.h"

#include <utility>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"

namespace canary::server {

CommandTracker::CommandTracker(CommandTrackerOptions options,
                               storage::StationStore* store, const Clock* clock,
                               Hooks hooks)
    : options_(options),
      store_(store),
      clock_(clock),
      hooks_(std::move(hooks)) {}

Result<storage::CommandRecord> CommandTracker::Issue(
    const std::string& robot, const robot_link::CommandArgs& args,
    const std::string& issued_by) {
  storage::CommandRecord c;
  c.robot = robot;
  c.command = std::string(robot_link::CommandName(args));
  c.args_json = robot_link::EncodeCommandArgs(args);
  c.state = CommandState::kSent;
  c.created = c.updated = clock_->Now();
  c.issued_by = issued_by;
  auto id = store_->InsertCommand(c);
  if (!id) {
    if (hooks_.storage_failed) hooks_.storage_failed(id.error().message);
    return MakeError("storage_error",
                     "command not recorded, not sent: " + id.error().message);
  }
  c.id = *id;
  CANARY_LOG(Info) << "command " << c.id << " " << c.command << " "
                   << (c.args_json.size() > 200
                           ? c.args_json.substr(0, 200) + "..."
                           : c.args_json)
                   << " to robot " << c.robot << " by " << c.issued_by;
  auto& active = active_[c.id];
  active.record = c;
  Send(active);
  return c;
}

void CommandTracker::Send(Active& a) {
  if (!hooks_.send || !hooks_.send(a.record)) return;
  a.sent = clock_->SteadyNow();
  ++sent_;
}

void CommandTracker::SetState(storage::CommandRecord& c,
                              robot_link::CommandState state,
                              const std::string& message,
                              std::optional<double> progress_pct) {
  // A report without progress keeps the last one; done is all the way.
  if (!progress_pct) {
    progress_pct = state == robot_link::CommandState::kDone && c.progress_pct
                       ? std::optional<double>(100.0)
                       : c.progress_pct;
  }
  if (c.state == state && c.message == message &&
      c.progress_pct == progress_pct) {
    return;  // A resent report.
  }
  c.state = state;
  c.message = message;
  c.progress_pct = progress_pct;
  c.updated = clock_->Now();
  if (auto st = store_->UpdateCommand(c); !st) {
    if (hooks_.storage_failed) hooks_.storage_failed(st.error().message);
    CANARY_LOG(Error) << "storing command " << c.id
                      << " state failed: " << st.error().message;
  }
  CANARY_LOG(Info) << "command " << c.id << " (" << c.command << ", robot "
                   << c.robot << "): " << CommandStateName(state)
                   << (message.empty() ? "" : ": " + message);
  if (hooks_.changed) hooks_.changed(c);
}

std::optional<Error> CommandTracker::Report(
    const std::string& robot, const robot_link::CommandStateReport& report) {
  int64_t id = 0;
  const bool numeric =
      !report.command_id.empty() && report.command_id.size() <= 18 &&
      report.command_id.find_first_not_of("0123456789") == std::string::npos;
  if (numeric) id = std::stoll(report.command_id);
  auto it = active_.find(id);
  if (it == active_.end()) {
    // A final state we already have (a resend), or a command from before a
    // station restart: the database has it.
    std::optional<storage::CommandRecord> stored;
    if (numeric) {
      if (auto list = store_->ListCommands(robot, 1000)) {
        for (auto& c : *list) {
          if (c.id == id) stored = std::move(c);
        }
      }
    }
    if (!stored) {
      return Error{"unknown_command", "no command '" + report.command_id +
                                          "' was sent to this robot"};
    }
    it = active_.emplace(id, Active{std::move(*stored), std::nullopt}).first;
  }
  auto& c = it->second.record;
  if (c.robot != robot) {
    return Error{"unknown_command", "command '" + report.command_id +
                                        "' belongs to another robot"};
  }
  // A final state stays final; only the robot's own final word may replace
  // the station's "timeout" (it did answer, late).
  if (IsFinal(c.state) &&
      (!IsFinal(report.state) || c.state != CommandState::kTimeout)) {
    active_.erase(it);
    return std::nullopt;
  }
  SetState(c, report.state, report.message, report.progress_pct);
  if (robot_link::IsFinal(report.state)) active_.erase(it);
  return std::nullopt;
}

void CommandTracker::Reconnected(const std::string& robot) {
  const auto now = clock_->Now();
  for (auto it = active_.begin(); it != active_.end();) {
    auto& c = it->second.record;
    if (c.robot != robot || c.state != CommandState::kSent) {
      ++it;
      continue;
    }
    if (now - c.created < options_.resend_window_s) {
      Send(it->second);
      ++it;
    } else {
      SetState(c, robot_link::CommandState::kTimeout,
               "no answer before the link dropped", std::nullopt);
      it = active_.erase(it);
    }
  }
}

void CommandTracker::Expire(
    const std::function<bool(const std::string& robot)>& connected) {
  const auto steady_now = clock_->SteadyNow();
  const auto now = clock_->Now();
  for (auto it = active_.begin(); it != active_.end();) {
    auto& c = it->second.record;
    const auto& a = it->second;
    // Never sent (no link at the time) counts as sent long ago.
    const bool answer_overdue =
        !a.sent || steady_now - *a.sent > options_.answer_timeout_s;
    if (c.state == CommandState::kSent &&
        ((answer_overdue && connected(c.robot)) ||
         now - c.created > options_.resend_window_s)) {
      SetState(c, robot_link::CommandState::kTimeout,
               "the robot did not answer", std::nullopt);
      it = active_.erase(it);
    } else {
      ++it;
    }
  }
}

}  // namespace canary::server
