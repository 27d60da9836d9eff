#include "server/core/alarm_book.h"

#include <gtest/gtest.h>

#include <vector>

#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

struct ShownAlarm {
  storage::AlarmRecord alarm;
  AlarmBook::Shown how;
  bool stored, must_deliver;
};

class AlarmBookTest : public ::testing::Test {
 protected:
  void SetUp() override { Make({}); }
  void Make(AlarmBookOptions options) {
    book_.emplace(
        options, &db_.store(), &health_,
        AlarmBook::Hooks{
            [this](const storage::AlarmRecord& a, AlarmBook::Shown how,
                   bool stored, bool must_deliver) {
              shown_.push_back({a, how, stored, must_deliver});
            },
            [this](const storage::AlarmRecord& a) {
              stored_late_.push_back(a);
            }});
  }
  storage::AlarmRecord Alarm(uint64_t seq, std::string boot = "boot-1") {
    storage::AlarmRecord a;
    a.robot = "ugv1";
    a.boot_id = std::move(boot);
    a.seq = seq;
    a.sensor_id = "mox";
    a.gas = "CH4";
    a.value = 1.2;
    a.unit = "%vol";
    a.level = "A1";
    a.threshold = 1.0;
    a.x_m = seq;
    a.y_m = 2;
    a.time = a.robot_time = a.received = clock_.Now();
    a.peak_value = a.value;
    a.peak_time = a.time;
    return a;
  }
  std::vector<storage::AlarmEventRecord> History(int64_t id) {
    auto events = db_->ListAlarmEvents(id);
    EXPECT_TRUE(events.has_value());
    return events.value_or(std::vector<storage::AlarmEventRecord>{});
  }

  testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  std::optional<AlarmBook> book_;
  std::vector<ShownAlarm> shown_;
  std::vector<storage::AlarmRecord> stored_late_;
};

TEST_F(AlarmBookTest, AnAlarmIsStoredOnceShownAndKeptNewestFirst) {
  const auto first = book_->Commit(Alarm(5));
  ASSERT_TRUE(first.has_value());
  EXPECT_GT(*first, 0);
  const auto second = book_->Commit(Alarm(6));
  ASSERT_TRUE(second.has_value());
  ASSERT_EQ(shown_.size(), 2u);
  EXPECT_EQ(shown_[0].how, AlarmBook::Shown::kRaised);
  EXPECT_TRUE(shown_[0].stored);
  EXPECT_TRUE(shown_[0].must_deliver);
  EXPECT_EQ(shown_[0].alarm.id, *first);
  ASSERT_EQ(book_->recent().size(), 2u);
  EXPECT_EQ(book_->recent()[0].id, *second);
  EXPECT_EQ(book_->counters().raised, 2u);
  // The same reading again (resent after a restart): not stored or shown.
  EXPECT_FALSE(book_->Commit(Alarm(5)).has_value());
  EXPECT_EQ(shown_.size(), 2u);
  EXPECT_EQ(book_->counters().duplicates, 1u);
  EXPECT_EQ(book_->counters().raised, 2u);
  auto stored = db_->FindAlarm(*first);
  ASSERT_TRUE(stored.has_value() && stored->has_value());
  EXPECT_EQ((*stored)->seq, 5u);
}

TEST_F(AlarmBookTest, ARefusedAlarmIsShownHeldAndHoldsTheRobotsAck) {
  ASSERT_TRUE(book_->Commit(Alarm(3)).has_value());
  db_.Refuse("alarms");
  const auto held = book_->Commit(Alarm(7));
  ASSERT_TRUE(held.has_value());
  EXPECT_EQ(*held, 0);
  ASSERT_EQ(shown_.size(), 2u);
  EXPECT_FALSE(shown_[1].stored);
  EXPECT_TRUE(shown_[1].must_deliver);
  EXPECT_EQ(book_->unstored(), 1u);
  EXPECT_TRUE(health_.view().failing);
  EXPECT_NE(health_.view().last_error.find("disk on fire"), std::string::npos);
  // Acked up to just before it; another boot's seqs are not held.
  EXPECT_EQ(book_->AckLimit("ugv1", "boot-1", 12), 6u);
  EXPECT_EQ(book_->AckLimit("ugv1", "boot-2", 12), 12u);
  EXPECT_EQ(book_->AckLimit("uav1", "boot-1", 12), 12u);
  // Still refused: still held.
  book_->RetryUnstored();
  EXPECT_EQ(book_->unstored(), 1u);
  EXPECT_EQ(shown_.size(), 2u);
  // The disk is back: stored, shown as stored, its lifecycle re-keyed.
  db_.Allow("alarms");
  book_->RetryUnstored();
  EXPECT_EQ(book_->unstored(), 0u);
  EXPECT_FALSE(health_.view().failing);
  ASSERT_EQ(stored_late_.size(), 1u);
  const int64_t id = stored_late_[0].id;
  EXPECT_GT(id, 0);
  ASSERT_EQ(shown_.size(), 3u);
  EXPECT_TRUE(shown_[2].stored);
  EXPECT_EQ(shown_[2].alarm.id, id);
  EXPECT_EQ(book_->recent()[0].id, id);
  EXPECT_EQ(book_->AckLimit("ugv1", "boot-1", 12), 12u);
  const auto history = History(id);
  ASSERT_EQ(history.size(), 1u);
  EXPECT_EQ(history[0].type, storage::AlarmStep::kRaised);
}

TEST_F(AlarmBookTest, HeldAlarmsAreRetriedInOrderAndAResendIsDroppedOnce) {
  db_.Refuse("alarms");
  book_->Commit(Alarm(4));
  book_->Commit(Alarm(5));
  EXPECT_EQ(book_->AckLimit("ugv1", "boot-1", 9), 3u);
  db_.Allow("alarms");
  // seq 4 reached the database another way meanwhile (a restarted
  // station's copy): the retry takes it as stored, once.
  ASSERT_TRUE(db_->InsertAlarm(Alarm(4)).has_value());
  book_->RetryUnstored();
  EXPECT_EQ(book_->unstored(), 0u);
  ASSERT_EQ(stored_late_.size(), 1u);
  EXPECT_EQ(stored_late_[0].seq, 5u);
}

TEST_F(AlarmBookTest, StepsGoToTheRowAndTheHistoryAndPeaksMayBeDropped) {
  const auto id = book_->Commit(Alarm(8));
  ASSERT_TRUE(id.has_value() && *id > 0);
  auto a = Alarm(8);
  a.id = *id;
  book_->StoreRaisedStep(a);
  a.level = "A2";
  book_->RecordStep(a, storage::AlarmStep::kEscalated, clock_.Now(), 2.5,
                    {3, 4, 0, true}, "");
  a.peak_value = 3.1;
  book_->RecordStep(a, std::nullopt, clock_.Now(), 0, {}, "");  // A new peak.
  a.state = storage::AlarmState::kCleared;
  a.cleared = clock_.Now();
  book_->RecordStep(a, storage::AlarmStep::kCleared, clock_.Now(), 0.2,
                    {0, 0, 0, false}, "");
  ASSERT_EQ(shown_.size(), 4u);
  EXPECT_EQ(shown_[1].how, AlarmBook::Shown::kUpdated);
  EXPECT_TRUE(shown_[1].must_deliver);
  EXPECT_FALSE(shown_[2].must_deliver);  // A peak: the next one replaces it.
  EXPECT_EQ(book_->recent()[0].state, storage::AlarmState::kCleared);
  const auto history = History(*id);
  ASSERT_EQ(history.size(), 3u);
  EXPECT_EQ(history[0].type, storage::AlarmStep::kRaised);
  EXPECT_EQ(history[1].type, storage::AlarmStep::kEscalated);
  EXPECT_EQ(history[1].x_m, 3);
  EXPECT_EQ(history[2].type, storage::AlarmStep::kCleared);
  EXPECT_FALSE(history[2].position_known);
  auto row = db_->FindAlarm(*id);
  ASSERT_TRUE(row.has_value() && row->has_value());
  EXPECT_EQ((*row)->level, "A2");
  EXPECT_EQ((*row)->state, storage::AlarmState::kCleared);
  EXPECT_EQ((*row)->peak_value, 3.1);
}

TEST_F(AlarmBookTest, MemoryIsBounded) {
  Make({/*recent_alarms=*/3, /*max_unstored_alarms=*/2});
  db_.Refuse("alarms");
  for (uint64_t seq = 1; seq <= 5; ++seq) book_->Commit(Alarm(seq));
  EXPECT_EQ(book_->recent().size(), 3u);
  EXPECT_EQ(book_->recent()[0].seq, 5u);
  EXPECT_EQ(book_->unstored(), 2u);  // The oldest held were given up.
  EXPECT_EQ(book_->AckLimit("ugv1", "boot-1", 9), 3u);
  EXPECT_EQ(health_.view().errors, 5u);
}

}  // namespace
}  // namespace canary::server
