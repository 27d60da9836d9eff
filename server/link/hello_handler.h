// A robot's hello (docs/robot-link.md § 5.1), from its link to its welcome:
// the link checked against the robot it already belongs to, the token's
// hash against the provisioned one (a refusal closes the link and tells the
// robot only that authentication failed), the robot's state made or found
// (at most 64), one live link per robot (the newer wins), a boot this run
// has not seen continued from what the database remembers of it (its
// sequence number, its odometry corrections) or started afresh, the sensors
// it declares, then "welcome" with the last seq decided and a time_sync.
// Pipeline thread.
#ifndef CANARY_SERVER_LINK_HELLO_HANDLER_H_
#define CANARY_SERVER_LINK_HELLO_HANDLER_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "common/result.h"
#include "robot-link/protocol/messages.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/command_tracker.h"
#include "server/core/gas_sensors.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/link/link_registry.h"
#include "server/link/robot_registry.h"
#include "server/net/websocket_session.h"
#include "storage/station_store.h"

namespace canary::server {

class HelloHandler {
 public:
  struct Deps {
    RobotRegistry* robots = nullptr;
    LinkRegistry* links = nullptr;
    storage::StationStore* store = nullptr;
    StorageHealth* health = nullptr;
    const AlarmBook* alarms = nullptr;  // What is acked waits for storage.
    GasSensors* sensors = nullptr;      // The sensors each hello declares.
    SiteFrameService* site_frame = nullptr;
    CommandTracker* commands = nullptr;  // Young commands resent.
    const Clock* clock = nullptr;
    std::string version;  // The station's, in the welcome.
    // Counted (for /api/health): hellos refused, hellos accepted.
    std::atomic<uint64_t>* auth_failures = nullptr;
    std::atomic<uint64_t>* messages_accepted = nullptr;
    // An error frame to the robot (counted by the caller).
    std::function<void(const std::shared_ptr<WebSocketSession>&, const Error&,
                       std::optional<uint64_t> seq)>
        reject;
    // Any other frame to the robot.
    std::function<void(const std::shared_ptr<WebSocketSession>&,
                       std::string frame)>
        send;
    // A boot this run has not seen: its SLAM starts again.
    std::function<void(const std::string& robot)> new_boot;
  };
  // Odometry corrections of a boot loaded after a station restart.
  static constexpr int64_t kCorrectionsLoaded = 100'000;

  // Everything in 'deps' outlives the handler.
  explicit HelloHandler(Deps deps) : deps_(std::move(deps)) {}

  // 'message' is a hello that came on 'session' at 'received' (station
  // clock). Cost: two or three database reads and two writes; a continuing
  // boot's corrections loaded (at most kCorrectionsLoaded).
  void Handle(const std::shared_ptr<WebSocketSession>& session,
              const robot_link::RobotMessage& message, Time received);

 private:
  // A boot this run has not seen: continued from 'stored' when it is that
  // boot (a station restart), else started afresh.
  void StartBoot(RobotState& robot, const robot_link::Hello& hello,
                 const storage::RobotRecord& stored);

  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_HELLO_HANDLER_H_
