// Every frame a robot link delivers, on the pipeline thread
// (docs/robot-link.md § 3): a hello goes to the HelloHandler; anything else
// only on a link that said hello, for that link's robot. Each sequenced
// message is decided once (a resend is dropped quietly and acknowledged
// again), checked for plausibility, then handed to its handler; refusals go
// back as error frames, counted by code. Also the link's own traffic:
// time sync, cumulative acks (persisted first), links that never said hello
// closed. Pipeline thread; not thread-safe, except counters().
#ifndef CANARY_SERVER_LINK_ROBOT_LINK_HANDLER_H_
#define CANARY_SERVER_LINK_ROBOT_LINK_HANDLER_H_

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "common/result.h"
#include "robot-link/protocol/codec.h"
#include "robot-link/protocol/messages.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/command_tracker.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_sensors.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/link/hello_handler.h"
#include "server/link/link_registry.h"
#include "server/link/robot_registry.h"
#include "server/net/websocket_session.h"
#include "storage/station_store.h"

namespace canary::server {

struct RobotLinkOptions {
  // Faster than any ground robot or small UAV: odometry implying it is
  // corrupt ("implausible_motion").
  double max_plausible_speed_mps = 50.0;
  // State the station keeps per robot: more is refused ("too_many_gases",
  // "too_many_sensors").
  std::size_t max_gases_per_robot = 16;
  std::size_t max_gas_sensors_per_robot = 32;
  // A time_sync to each robot this often (its clock offset and rate).
  double time_sync_period_s = 5.0;
  // At most one ack per link in this time (§ 3.7): the robots tick is
  // 100 ms, but a tick's work varies, so it alone does not space them.
  double min_ack_interval_s = 0.1;
};

class RobotLinkHandler {
 public:
  // For /api/health; any thread.
  struct Counters {
    std::atomic<uint64_t> messages_accepted{0};
    std::atomic<uint64_t> messages_rejected{0};
    std::atomic<uint64_t> duplicates_dropped{0};
    std::atomic<uint64_t> auth_failures{0};  // Hellos refused.
    std::atomic<uint64_t> commands_sent{0};
  };
  // What each accepted message does, by type (an empty one: the message is
  // only counted). 'received' is the station's clock at arrival.
  template <class Message>
  using Handler = std::function<void(RobotState&, const robot_link::Envelope&,
                                     const Message&, Time received)>;
  struct Handlers {
    Handler<robot_link::Odometry> odometry;
    Handler<robot_link::LaserScanMessage> scan;
    Handler<robot_link::GasReading> gas;
    Handler<robot_link::Warning> warning;
    Handler<robot_link::GpsFix> gps;
    Handler<robot_link::StereoFrame> stereo;
    Handler<robot_link::PointCloud> cloud;
  };
  struct Deps {
    RobotRegistry* robots = nullptr;
    LinkRegistry* links = nullptr;
    storage::StationStore* store = nullptr;
    StorageHealth* health = nullptr;
    const AlarmBook* alarms = nullptr;  // What is acked waits for storage.
    GasSensors* sensors = nullptr;
    SiteFrameService* site_frame = nullptr;
    CommandTracker* commands = nullptr;     // Command states reported.
    const GasAlarms* gas_alarms = nullptr;  // Its channels, for the limits.
    const Clock* clock = nullptr;
    std::string version;  // The station's, in the welcome.
    // Every frame sent to a robot, before it goes (the traffic capture);
    // may be empty.
    std::function<void(uint64_t session_id, const std::string& frame)> sending;
    // A boot this run has not seen: its SLAM starts again.
    std::function<void(const std::string& robot)> new_boot;
    Handlers handlers;
  };

  // Everything in 'deps' outlives the handler.
  RobotLinkHandler(RobotLinkOptions options, Deps deps);

  // One frame that came on 'session' at 'received' (station clock):
  // 'decoded' as robot_link::Decode or DecodeBinary gave it, with the
  // facts it could read of a frame that did not decode.
  void Handle(const std::shared_ptr<WebSocketSession>& session,
              Result<robot_link::RobotMessage> decoded,
              const robot_link::FrameFacts& facts, Time received);

  // An error frame to the robot, naming 'seq' when known; counted by
  // code, per robot too once its link said hello. An "auth_failed" one
  // is delivered even to a lagging link.
  void Reject(const std::shared_ptr<WebSocketSession>& session,
              const Error& error, std::optional<uint64_t> seq);
  // Every frame to a robot goes through here.
  void Send(const std::shared_ptr<WebSocketSession>& session, std::string frame,
            bool must_deliver = false);
  // A recorded command (core/command_tracker.h) onto its robot's link, to
  // be delivered even to a lagging one. False when the robot has no link
  // now (it waits for a reconnect or times out) or its stored arguments no
  // longer decode.
  bool SendCommand(const storage::CommandRecord& command);

  // Each connected robot's cumulative ack of what was decided and stored
  // (short of its oldest alarm the database still holds), its seq
  // persisted first: what is acknowledged is never taken again after a
  // station restart. Cost: one database write per robot whose ack moved.
  void SendAcks();
  // A time_sync to each connected robot due one.
  void SendTimeSyncs();
  // Closes the links that never said hello within the links' deadline.
  void CloseSilentLinks();

  const Counters& counters() const { return counters_; }
  // Refusals by error code (pipeline thread).
  const std::map<std::string, uint64_t>& rejected_by_code() const {
    return rejected_by_code_;
  }

 private:
  void HandleMessage(const std::shared_ptr<WebSocketSession>& session,
                     const robot_link::RobotMessage& message, Time received);
  // A frame that failed to decode: refused, naming its seq when it could
  // be read; decided only when facts.decides_seq.
  void RejectUndecodable(const std::shared_ptr<WebSocketSession>& session,
                         const Error& error,
                         const robot_link::FrameFacts& facts);
  std::optional<Error> Implausible(
      const RobotState& robot, const robot_link::RobotMessage& message) const;
  void HandleTimeReply(RobotState& robot, const robot_link::TimeReply& reply,
                       Time received);

  const RobotLinkOptions options_;
  const Deps deps_;
  Counters counters_;
  std::map<std::string, uint64_t> rejected_by_code_;
  HelloHandler hello_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_ROBOT_LINK_HANDLER_H_
