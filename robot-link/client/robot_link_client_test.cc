#include "robot-link/client/robot_link_client.h"

#include <gtest/gtest.h>

namespace canary::robot_link {
namespace {

TEST(ParseWsUrlTest, ParsesHostPortAndPath) {
  auto u = ParseWsUrl("ws://127.0.0.1:8080");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->host, "127.0.0.1");
  EXPECT_EQ(u->port, "8080");
  EXPECT_EQ(u->path, "/robot");
  u = ParseWsUrl("ws://station.local/custom");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->host, "station.local");
  EXPECT_EQ(u->port, "80");
  EXPECT_EQ(u->path, "/custom");
}

TEST(ParseWsUrlTest, RejectsBadUrls) {
  EXPECT_FALSE(ParseWsUrl("http://127.0.0.1:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("ws://:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("ws://host:80a").has_value());
}

}  // namespace
}  // namespace canary::robot_link
