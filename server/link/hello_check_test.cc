#include "server/link/hello_check.h"

#include <gtest/gtest.h>

#include "common/security/token.h"

namespace canary::server {
namespace {

storage::RobotRecord Provisioned(const std::string& token,
                                 const std::string& kind = "ugv") {
  storage::RobotRecord r;
  r.id = "ugv1";
  r.kind = kind;
  r.token_sha256 = security::Sha256Hex(token);
  return r;
}

robot_link::Hello Hello(
    const std::string& token,
    robot_link::RobotKind kind = robot_link::RobotKind::kUgv) {
  robot_link::Hello h;
  h.token = token;
  h.kind = kind;
  h.boot_id = "b1";
  return h;
}

using Lookup = Result<std::optional<storage::RobotRecord>>;

TEST(HelloCheckTest, TheProvisionedTokenAndKindGetIn) {
  const std::string token = "0123456789abcdef0123456789abcdef";
  EXPECT_EQ(HelloRefusal("ugv1", Hello(token), Lookup(Provisioned(token))), "");
}

TEST(HelloCheckTest, EverythingElseIsRefusedWithItsReason) {
  const std::string token = "0123456789abcdef0123456789abcdef";
  EXPECT_EQ(
      HelloRefusal("ugv1", Hello(token + "x"), Lookup(Provisioned(token))),
      "wrong token");
  EXPECT_EQ(HelloRefusal("ugv1", Hello(""), Lookup(Provisioned(token))),
            "wrong token");
  EXPECT_EQ(HelloRefusal("ugv9", Hello(token), Lookup(std::nullopt)),
            "robot is not provisioned (canary-station robots add ugv9)");
  // Seen once but never given a token (or its token revoked).
  storage::RobotRecord revoked = Provisioned(token);
  revoked.token_sha256.clear();
  EXPECT_EQ(HelloRefusal("ugv1", Hello(""), Lookup(revoked)),
            "robot is not provisioned (canary-station robots add ugv1)");
  EXPECT_EQ(HelloRefusal("ugv1", Hello(token, robot_link::RobotKind::kUav),
                         Lookup(Provisioned(token))),
            "provisioned as ugv, hello says uav");
  EXPECT_EQ(HelloRefusal("ugv1", Hello(token),
                         Lookup(MakeError("storage_error", "disk I/O error"))),
            "the station cannot read its robot registry (disk I/O error)");
}

}  // namespace
}  // namespace canary::server
