// Whether a robot's hello may open its link: the token against the one
// provisioned for that id (canary-station robots add), and the kind.
#ifndef CANARY_SERVER_LINK_HELLO_CHECK_H_
#define CANARY_SERVER_LINK_HELLO_CHECK_H_

#include <optional>
#include <string>

#include "common/result.h"
#include "robot-link/protocol/messages.h"
#include "storage/station_store.h"

namespace canary::server {

// Why robot 'robot_id' saying 'hello' must be refused, or "" when it may
// connect. 'record' is the registry's answer for that id (an error when
// the database could not be read: refused too). The token is compared by
// its SHA-256 in constant time. The reason is for the station's log: the
// robot is told only that authentication failed.
std::string HelloRefusal(
    const std::string& robot_id, const robot_link::Hello& hello,
    const Result<std::optional<storage::RobotRecord>>& record);

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_HELLO_CHECK_H_
