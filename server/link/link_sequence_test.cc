#include "server/link/link_sequence.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

using namespace std::chrono_literals;

TEST(LinkSequenceTest, EachSeqIsDecidedOnceAndAResendIsAckedAgain) {
  LinkSequence seq;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(seq.Decide(1));
  EXPECT_TRUE(seq.Decide(3));  // Gaps are the robot's (dropped bulk data).
  EXPECT_FALSE(seq.Decide(2));
  EXPECT_FALSE(seq.Decide(3));
  EXPECT_EQ(seq.decided(), 3u);
  ASSERT_EQ(seq.AckDue(3, t0, 100ms), 3u);
  seq.Acked(3, t0);
  EXPECT_FALSE(seq.AckDue(3, t0 + 1s, 100ms));  // Nothing new.
  // The robot resends 3 (it missed the ack): dropped, and acked again.
  EXPECT_FALSE(seq.Decide(3));
  EXPECT_EQ(seq.AckDue(3, t0 + 1s, 100ms), 3u);
}

TEST(LinkSequenceTest, AcksAreSpacedAndHeldShortOfWhatIsNotDone) {
  LinkSequence seq;
  const auto t0 = std::chrono::steady_clock::now();
  for (uint64_t s = 1; s <= 10; ++s) EXPECT_TRUE(seq.Decide(s));
  // The caller holds the ack at 6 (an alarm of 7 not stored yet).
  ASSERT_EQ(seq.AckDue(6, t0, 100ms), 6u);
  seq.Acked(6, t0);
  EXPECT_FALSE(seq.AckDue(10, t0 + 50ms, 100ms));  // Too soon.
  EXPECT_EQ(seq.AckDue(10, t0 + 100ms, 100ms), 10u);
  EXPECT_FALSE(seq.AckDue(5, t0 + 1s, 100ms));  // Never backwards.
}

TEST(LinkSequenceTest, WhatIsAckedIsPersistedFirst) {
  LinkSequence seq;
  seq.ContinueBoot(40);  // A station restart: the boot went on.
  EXPECT_TRUE(seq.Persisted(40));
  EXPECT_FALSE(seq.Decide(40));
  EXPECT_TRUE(seq.Decide(41));
  EXPECT_FALSE(seq.Persisted(41));
  seq.Saved(41);
  EXPECT_TRUE(seq.Persisted(41));
  // A new link's welcome acknowledges what the caller allows.
  seq.Welcome(41);
  EXPECT_EQ(seq.acked(), 41u);
  EXPECT_FALSE(seq.AckDue(41, std::chrono::steady_clock::now(), 100ms));
  // A new boot starts again from its stored value (0: never seen).
  seq.ContinueBoot(0);
  EXPECT_TRUE(seq.Decide(1));
}

}  // namespace
}  // namespace canary::server
