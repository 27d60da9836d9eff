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

TEST(ParseWsUrlTest, PlainDefaultsToPort80) {
  auto u = ParseWsUrl("ws://station.local");
  ASSERT_TRUE(u.has_value());
  EXPECT_FALSE(u->tls);
  EXPECT_EQ(u->host, "station.local");
  EXPECT_EQ(u->port, "80");
  EXPECT_EQ(u->path, "/robot");
  EXPECT_EQ(FormatWsUrl(*u), "ws://station.local:80/robot");
  u = ParseWsUrl("ws://station.local/");  // A bare "/" keeps /robot.
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->path, "/robot");
}

TEST(ParseWsUrlTest, ParsesWss) {
  auto u = ParseWsUrl("wss://127.0.0.1:8443/robot");
  ASSERT_TRUE(u.has_value());
  EXPECT_TRUE(u->tls);
  EXPECT_EQ(u->host, "127.0.0.1");
  EXPECT_EQ(u->port, "8443");
  EXPECT_EQ(u->path, "/robot");
  EXPECT_EQ(FormatWsUrl(*u), "wss://127.0.0.1:8443/robot");
  u = ParseWsUrl("wss://station.mine.example/link");
  ASSERT_TRUE(u.has_value());
  EXPECT_TRUE(u->tls);
  EXPECT_EQ(u->host, "station.mine.example");
  EXPECT_EQ(u->port, "443");  // The default for wss.
  EXPECT_EQ(u->path, "/link");
  u = ParseWsUrl("wss://localhost");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->port, "443");
  EXPECT_EQ(u->path, "/robot");
  u = ParseWsUrl("WSS://localhost");  // Schemes are case-insensitive.
  ASSERT_TRUE(u.has_value());
  EXPECT_TRUE(u->tls);
  u = ParseWsUrl("Ws://localhost");
  ASSERT_TRUE(u.has_value());
  EXPECT_FALSE(u->tls);
}

TEST(ParseWsUrlTest, ParsesBracketedIpv6) {
  auto u = ParseWsUrl("wss://[fd00::1]:8443/robot");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->host, "fd00::1");  // Without brackets: resolver and checks.
  EXPECT_EQ(u->port, "8443");
  EXPECT_EQ(FormatWsUrl(*u), "wss://[fd00::1]:8443/robot");
  u = ParseWsUrl("ws://[::1]");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->host, "::1");
  EXPECT_EQ(u->port, "80");
}

TEST(ParseWsUrlTest, RejectsBadUrls) {
  EXPECT_FALSE(ParseWsUrl("http://127.0.0.1:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("https://127.0.0.1:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("wss:/127.0.0.1:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("tls://127.0.0.1:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("127.0.0.1:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("").has_value());
  EXPECT_FALSE(ParseWsUrl("ws://:8080").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://").has_value());
  EXPECT_FALSE(ParseWsUrl("wss:///robot").has_value());
  EXPECT_FALSE(ParseWsUrl("ws://host:80a").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://host:").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://host:0").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://host:65536").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://host:123456").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://user@host:8443").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://fd00::1:8443").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://[fd00::1:8443").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://[not-v6]:8443").has_value());
  EXPECT_FALSE(ParseWsUrl("wss://[::1]8443").has_value());
}

TEST(RobotLinkClientTest, RefusesCaFileForPlainStation) {
  RobotLinkClientOptions options;
  options.station = *ParseWsUrl("ws://127.0.0.1:9");
  options.robot_id = "r1";
  options.ca_file = "/nonexistent/ca.pem";
  RobotLinkClient client(options);
  const auto st = client.Start();
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().message.find("not wss://"), std::string::npos)
      << st.error().message;
}

TEST(RobotLinkClientTest, RefusesUnreadableCaFile) {
  RobotLinkClientOptions options;
  options.station = *ParseWsUrl("wss://127.0.0.1:9");
  options.robot_id = "r1";
  options.ca_file = "/nonexistent/ca.pem";
  RobotLinkClient client(options);
  const auto st = client.Start();
  ASSERT_FALSE(st.has_value());
  EXPECT_NE(st.error().message.find("/nonexistent/ca.pem"), std::string::npos)
      << st.error().message;
}

}  // namespace
}  // namespace canary::robot_link
