#include "server/core/command_tracker.h"

#include <gtest/gtest.h>

#include <set>
#include <vector>

#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

using robot_link::CommandState;
using namespace std::chrono_literals;

// A real SQLite file; the tracker on a clock the test moves.
class CommandTrackerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tracker_.emplace(
        CommandTrackerOptions{}, &db_.store(), &clock_,
        CommandTracker::Hooks{
            [this](const storage::CommandRecord& c) {
              if (!linked_.count(c.robot)) return false;
              sends_.push_back(c.id);
              return true;
            },
            [this](const storage::CommandRecord& c) { changes_.push_back(c); },
            [this](const std::string& m) { storage_errors_.push_back(m); }});
  }

  storage::CommandRecord Stored(int64_t id) {
    auto list = db_->ListCommands("", 1000);
    EXPECT_TRUE(list.has_value());
    for (const auto& c : *list) {
      if (c.id == id) return c;
    }
    ADD_FAILURE() << "command " << id << " not stored";
    return {};
  }

  robot_link::CommandStateReport ReportOf(int64_t id, CommandState state,
                                          std::string message = "") {
    return {std::to_string(id), state, std::move(message), std::nullopt};
  }

  testing::TempStore db_;
  ManualClock clock_;
  std::optional<CommandTracker> tracker_;
  std::set<std::string> linked_{"ugv1"};
  std::vector<int64_t> sends_;
  std::vector<storage::CommandRecord> changes_;
  std::vector<std::string> storage_errors_;
};

TEST_F(CommandTrackerTest, ACommandIsRecordedWithWhoAskedThenSent) {
  auto c = tracker_->Issue("ugv1", robot_link::GoToPose{3, 4, std::nullopt},
                           "alice");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_GT(c->id, 0);
  EXPECT_EQ(c->command, "go_to_pose");
  EXPECT_EQ(c->state, CommandState::kSent);
  EXPECT_EQ(c->created, clock_.Now());
  EXPECT_EQ(sends_, std::vector<int64_t>{c->id});
  EXPECT_EQ(tracker_->sent(), 1u);
  EXPECT_EQ(tracker_->active(), 1u);
  const auto stored = Stored(c->id);
  EXPECT_EQ(stored.issued_by, "alice");
  EXPECT_EQ(stored.state, CommandState::kSent);
  EXPECT_EQ(stored.args_json, c->args_json);
}

TEST_F(CommandTrackerTest, ACommandTheDatabaseRefusesIsNeverSent) {
  db_.Refuse("commands");
  auto c = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, "storage_error");
  EXPECT_NE(c.error().message.find("disk on fire"), std::string::npos)
      << c.error().message;
  EXPECT_TRUE(sends_.empty());
  EXPECT_EQ(tracker_->active(), 0u);
  EXPECT_EQ(storage_errors_.size(), 1u);
}

TEST_F(CommandTrackerTest,
       ReportsMoveItToItsFinalStateAndResendsChangeNothing) {
  auto c = tracker_->Issue("ugv1", robot_link::ReturnHome{}, "bob");
  ASSERT_TRUE(c.has_value());
  clock_.Advance(1s);
  auto report = ReportOf(c->id, CommandState::kRunning, "on my way");
  report.progress_pct = 40;
  EXPECT_FALSE(tracker_->Report("ugv1", report).has_value());
  EXPECT_FALSE(tracker_->Report("ugv1", report).has_value());  // Resent.
  ASSERT_EQ(changes_.size(), 1u);
  EXPECT_EQ(changes_[0].state, CommandState::kRunning);
  EXPECT_EQ(changes_[0].progress_pct, 40);
  EXPECT_EQ(Stored(c->id).updated, clock_.Now());
  // Done without a progress figure is all the way.
  EXPECT_FALSE(tracker_->Report("ugv1", ReportOf(c->id, CommandState::kDone))
                   .has_value());
  ASSERT_EQ(changes_.size(), 2u);
  EXPECT_EQ(changes_[1].state, CommandState::kDone);
  EXPECT_EQ(changes_[1].progress_pct, 100);
  EXPECT_EQ(tracker_->active(), 0u);
  EXPECT_EQ(Stored(c->id).state, CommandState::kDone);
  // A resent final state, found in the database: nothing changes.
  EXPECT_FALSE(tracker_->Report("ugv1", ReportOf(c->id, CommandState::kDone))
                   .has_value());
  EXPECT_FALSE(tracker_->Report("ugv1", ReportOf(c->id, CommandState::kRunning))
                   .has_value());
  EXPECT_EQ(changes_.size(), 2u);
  EXPECT_EQ(Stored(c->id).state, CommandState::kDone);
}

TEST_F(CommandTrackerTest, UnknownAndOtherRobotsCommandsAreRefused) {
  linked_.insert("ugv2");
  auto c = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value());
  for (const std::string id : {"999", "", "abc", "12345678901234567890"}) {
    auto refused =
        tracker_->Report("ugv1", {id, CommandState::kDone, "", std::nullopt});
    ASSERT_TRUE(refused.has_value()) << id;
    EXPECT_EQ(refused->code, "unknown_command");
  }
  auto other = tracker_->Report("ugv2", ReportOf(c->id, CommandState::kDone));
  ASSERT_TRUE(other.has_value());
  EXPECT_NE(other->message.find("another robot"), std::string::npos);
  EXPECT_TRUE(changes_.empty());
  EXPECT_EQ(Stored(c->id).state, CommandState::kSent);
}

TEST_F(CommandTrackerTest,
       AnUnansweredCommandTimesOutOnlyWhileItsRobotIsLinked) {
  auto c = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value());
  bool connected = false;
  const auto is_connected = [&](const std::string&) { return connected; };
  clock_.Advance(11s);
  tracker_->Expire(is_connected);  // Offline: it may still be resent.
  EXPECT_TRUE(changes_.empty());
  connected = true;
  clock_.Advance(5s);
  tracker_->Expire(is_connected);
  ASSERT_EQ(changes_.size(), 1u);
  EXPECT_EQ(changes_[0].state, CommandState::kTimeout);
  EXPECT_EQ(changes_[0].message, "the robot did not answer");
  EXPECT_EQ(Stored(c->id).state, CommandState::kTimeout);
  EXPECT_EQ(tracker_->active(), 0u);
}

TEST_F(CommandTrackerTest, TheAnswerTimeoutRunsOnTheSteadyClock) {
  auto c = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value());
  clock_.StepWallClock(30s);  // NTP; under the resend window still.
  tracker_->Expire([](const std::string&) { return true; });
  EXPECT_TRUE(changes_.empty());
  clock_.StepWallClock(31s);  // Now past it by the wall clock: expired.
  tracker_->Expire([](const std::string&) { return true; });
  ASSERT_EQ(changes_.size(), 1u);
  EXPECT_EQ(changes_[0].state, CommandState::kTimeout);
}

TEST_F(CommandTrackerTest, AReconnectResendsYoungCommandsAndTimesOutOldOnes) {
  auto old_one = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  clock_.Advance(50s);
  auto young = tracker_->Issue("ugv1", robot_link::ReturnHome{}, "alice");
  ASSERT_TRUE(old_one.has_value() && young.has_value());
  clock_.Advance(15s);
  sends_.clear();
  tracker_->Reconnected("ugv1");
  EXPECT_EQ(sends_, std::vector<int64_t>{young->id});
  ASSERT_EQ(changes_.size(), 1u);
  EXPECT_EQ(changes_[0].id, old_one->id);
  EXPECT_EQ(changes_[0].message, "no answer before the link dropped");
  // The resend restarted the answer timeout.
  clock_.Advance(5s);
  tracker_->Expire([](const std::string&) { return true; });
  EXPECT_EQ(changes_.size(), 1u);
}

TEST_F(CommandTrackerTest, TheRobotsLateFinalWordReplacesTheStationsTimeout) {
  auto c = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value());
  clock_.Advance(11s);
  tracker_->Expire([](const std::string&) { return true; });
  ASSERT_EQ(Stored(c->id).state, CommandState::kTimeout);
  // A late progress report does not reopen it; a late final one replaces it.
  EXPECT_FALSE(tracker_->Report("ugv1", ReportOf(c->id, CommandState::kRunning))
                   .has_value());
  EXPECT_EQ(Stored(c->id).state, CommandState::kTimeout);
  EXPECT_FALSE(
      tracker_->Report("ugv1", ReportOf(c->id, CommandState::kDone, "stopped"))
          .has_value());
  EXPECT_EQ(Stored(c->id).state, CommandState::kDone);
  EXPECT_EQ(changes_.back().message, "stopped");
}

TEST_F(CommandTrackerTest, AStateTheDatabaseRefusesIsStillShownAndCounted) {
  auto c = tracker_->Issue("ugv1", robot_link::Stop{}, "alice");
  ASSERT_TRUE(c.has_value());
  db_.Refuse("commands");
  EXPECT_FALSE(tracker_->Report("ugv1", ReportOf(c->id, CommandState::kDone))
                   .has_value());
  ASSERT_EQ(changes_.size(), 1u);
  EXPECT_EQ(changes_[0].state, CommandState::kDone);
  EXPECT_EQ(storage_errors_.size(), 1u);
}

}  // namespace
}  // namespace canary::server
