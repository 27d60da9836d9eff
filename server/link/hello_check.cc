#include "server/link/hello_check.h"

#include "common/security/token.h"

namespace canary::server {

std::string HelloRefusal(
    const std::string& robot_id, const robot_link::Hello& hello,
    const Result<std::optional<storage::RobotRecord>>& record) {
  if (!record) {
    return "the station cannot read its robot registry (" +
           record.error().message + ")";
  }
  if (!record->has_value() || (*record)->token_sha256.empty()) {
    return "robot is not provisioned (canary-station robots add " + robot_id +
           ")";
  }
  if (!security::ConstantTimeEquals(security::Sha256Hex(hello.token),
                                    (*record)->token_sha256)) {
    return "wrong token";
  }
  const std::string kind = robot_link::RobotKindName(hello.kind);
  if ((*record)->kind != kind) {
    return "provisioned as " + (*record)->kind + ", hello says " + kind;
  }
  return {};
}

}  // namespace canary::server
