#include "server/net/connection_limit.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

namespace canary::server {
namespace {

TEST(ConnectionLimitTest, PerAddressAndInAllWithAShareKeptForOthers) {
  auto limit = std::make_shared<ConnectionLimit>(/*max_per_address=*/100,
                                                 /*max_total=*/16);
  std::vector<ConnectionLimit::Slot> held;
  // One address, holding connections half open, gets the first 12 (three
  // quarters), then only while it holds less than an eighth (2): no more.
  for (int i = 0; i < 40; ++i) {
    if (auto s = limit->TryAcquire("127.0.0.2")) held.push_back(std::move(s));
  }
  EXPECT_EQ(held.size(), 12u);
  EXPECT_EQ(limit->refused(), 28u);
  // Others still get in, up to the total.
  std::vector<ConnectionLimit::Slot> others;
  for (int i = 0; i < 4; ++i) {
    auto s = limit->TryAcquire("127.0.0." + std::to_string(10 + i));
    ASSERT_TRUE(s) << i;
    others.push_back(std::move(s));
  }
  EXPECT_EQ(limit->open(), 16);
  EXPECT_FALSE(limit->TryAcquire("127.0.0.20"));  // The total.
  // A released slot is free again.
  others.pop_back();
  EXPECT_TRUE(limit->TryAcquire("127.0.0.20"));
  held.clear();
  EXPECT_EQ(limit->open(), 3);
}

TEST(ConnectionLimitTest, OneAddressIsHeldToItsOwnLimit) {
  auto limit = std::make_shared<ConnectionLimit>(3, 1000);
  std::vector<ConnectionLimit::Slot> held;
  for (int i = 0; i < 3; ++i) held.push_back(limit->TryAcquire("10.0.0.1"));
  for (const auto& s : held) EXPECT_TRUE(s);
  EXPECT_FALSE(limit->TryAcquire("10.0.0.1"));
  EXPECT_TRUE(limit->TryAcquire("10.0.0.2"));
}

}  // namespace
}  // namespace canary::server
