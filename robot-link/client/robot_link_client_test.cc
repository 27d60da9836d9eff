#include "robot-link/client/robot_link_client.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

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

// What the robot was told is sent survives a kill right after Send(): the
// warning is on disk when Send() returns, not when the I/O thread gets to it.
TEST(RobotLinkClientTest, AReliableMessageIsOnDiskWhenSendReturns) {
  char tmpl[] = "/tmp/canary-client-XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const std::filesystem::path root(tmpl);
  RobotLinkClientOptions options;
  options.station = *ParseWsUrl("ws://127.0.0.1:9");  // Nobody listens.
  options.robot_id = "r1";
  options.state_dir = (root / "state").string();
  RobotLinkClient client(options);
  ASSERT_TRUE(client.Start().has_value());
  auto lines_on_disk = [&] {
    std::ifstream in(root / "state" / "outbox.log");
    std::string line;
    int n = 0;
    while (std::getline(in, line)) n += line.empty() ? 0 : 1;
    return n;
  };
  for (int i = 1; i <= 20; ++i) {
    client.Send(Warning{"g0", "CH4", 1.2, "%vol", "A1", 1.0, 1.0 * i, 2.0, 0.0,
                        std::nullopt, std::nullopt},
                FromUnixSeconds(1e9 + i));
    ASSERT_EQ(lines_on_disk(), i);
  }
  client.Stop();
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace canary::robot_link
