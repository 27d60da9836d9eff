#include "robot-link/client/outbox_store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "robot-link/protocol/codec.h"

namespace canary::robot_link {
namespace {

std::string TempDir() {
  char tmpl[] = "/tmp/canary-outbox-XXXXXX";
  const char* dir = ::mkdtemp(tmpl);
  EXPECT_NE(dir, nullptr);
  return std::string(dir) + "/state";  // Open creates the leaf.
}

OutboxEntry Gas(uint64_t seq, double value) {
  RobotMessage m{{kProtocolVersion, "gas", "ugv1", seq, FromUnixSeconds(1e9)},
                 GasReading{"g0", "CH4", value, "%vol", "ndir"}};
  return {seq, true, Encode(m)};
}

TEST(OutboxStoreTest, PendingEntriesAndTheSequenceSurviveARestart) {
  const std::string dir = TempDir();
  std::string boot_id;
  {
    auto store = OutboxStore::Open(dir, "ugv1", /*fsync=*/true);
    ASSERT_TRUE(store.has_value()) << store.error().message;
    boot_id = store->boot_id();
    EXPECT_EQ(store->first_free_seq(), 1u);
    ASSERT_TRUE(store->Reserve(4096));
    std::deque<OutboxEntry> pending;
    for (uint64_t seq = 1; seq <= 3; ++seq) {
      pending.push_back(Gas(seq, 0.1 * static_cast<double>(seq)));
      ASSERT_TRUE(store->Append(pending.back()));
    }
    pending.pop_front();
    ASSERT_TRUE(store->Acked(1, pending));
  }
  auto again = OutboxStore::Open(dir, "ugv1", true);
  ASSERT_TRUE(again.has_value()) << again.error().message;
  EXPECT_EQ(again->boot_id(), boot_id);  // Same boot: the sequence continues.
  EXPECT_EQ(again->first_free_seq(), 4097u);  // Past everything reserved.
  const auto loaded = again->TakeLoaded();
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0].seq, 2u);
  EXPECT_EQ(loaded[1].seq, 3u);
  EXPECT_EQ(loaded[1].frame, Gas(3, 0.1 * 3).frame);
  EXPECT_TRUE(loaded[0].droppable);
  std::filesystem::remove_all(std::filesystem::path(dir).parent_path());
}

TEST(OutboxStoreTest, ATornLastLineIsSkippedNotFatal) {
  const std::string dir = TempDir();
  {
    auto store = OutboxStore::Open(dir, "ugv1", false);
    ASSERT_TRUE(store.has_value());
    ASSERT_TRUE(store->Reserve(10));
    ASSERT_TRUE(store->Append(Gas(1, 0.5)));
  }
  {
    std::ofstream log(dir + "/outbox.log", std::ios::app);
    log << Gas(2, 0.6).frame.substr(0, 20);  // Power cut mid-append.
  }
  auto again = OutboxStore::Open(dir, "ugv1", false);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->TakeLoaded().size(), 1u);
  EXPECT_EQ(again->skipped_on_load(), 1u);
  std::filesystem::remove_all(std::filesystem::path(dir).parent_path());
}

TEST(OutboxStoreTest, ADirectoryBelongsToOneRobot) {
  const std::string dir = TempDir();
  ASSERT_TRUE(OutboxStore::Open(dir, "ugv1", false).has_value());
  auto other = OutboxStore::Open(dir, "ugv2", false);
  ASSERT_FALSE(other.has_value());
  EXPECT_EQ(other.error().code, "wrong_robot");
  EXPECT_FALSE(OutboxStore::Open("/proc/no/such/dir", "ugv1", false));
  std::filesystem::remove_all(std::filesystem::path(dir).parent_path());
}

}  // namespace
}  // namespace canary::robot_link
