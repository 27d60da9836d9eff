// Robot-side client of robot link v0: the library the simulator uses and a
// real robot would link. Owns one WebSocket to the station on its own I/O
// thread; Send() is thread-safe and never blocks on the network. On a dropped
// link it reconnects, says hello again and carries on with what is queued.
// (Store-and-forward with acknowledgements comes with robot link v1.)
#ifndef CANARY_ROBOT_LINK_CLIENT_ROBOT_LINK_CLIENT_H_
#define CANARY_ROBOT_LINK_CLIENT_ROBOT_LINK_CLIENT_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "common/result.h"
#include "robot-link/protocol/messages.h"

namespace canary::robot_link {

struct WsUrl {
  std::string host;
  std::string port;
  std::string path;
};
// Parses "ws://HOST[:PORT][/PATH]"; the path defaults to "/robot", port 80.
Result<WsUrl> ParseWsUrl(std::string_view url);

struct RobotLinkClientOptions {
  WsUrl station{"127.0.0.1", "8080", "/robot"};
  std::string robot_id;
  Hello hello;
  std::size_t max_queued_messages = 4096;  // Oldest dropped beyond this.
  double reconnect_delay_s = 1.0;  // First retry; doubles per failure, +-20 %.
  double max_reconnect_delay_s = 8.0;
  double connect_timeout_s = 5.0;
  // Fault injection for tests and the simulator: the probability that a
  // queued message is thrown away instead of sent (a lossy radio), seeded.
  double drop_probability = 0;
  uint64_t fault_seed = 1;
};

struct RobotLinkClientStats {
  uint64_t sent = 0;             // Messages written to the socket.
  uint64_t dropped = 0;          // Dropped because the queue was full.
  uint64_t errors_received = 0;  // Error frames from the station.
  uint64_t connects = 0;
  uint64_t fault_dropped = 0;  // Thrown away by drop_probability.
  uint64_t unacked = 0;  // Reliable messages the station has not acknowledged.
  uint64_t outbox_dropped = 0;  // Reliable messages lost to a full outbox.
  bool connected = false;
};

class RobotLinkClient {
 public:
  explicit RobotLinkClient(RobotLinkClientOptions options);
  ~RobotLinkClient();  // Stops.
  RobotLinkClient(const RobotLinkClient&) = delete;
  RobotLinkClient& operator=(const RobotLinkClient&) = delete;

  // Starts the I/O thread and the first connection attempt.
  void Start();
  // Queues 'payload' stamped 'stamp' with the next sequence number.
  // Thread-safe; ignored after Stop().
  void Send(Payload payload, Time stamp);
  // Waits until everything queued is written, every reliable message (gas
  // readings) is acknowledged and the link is up, at most 'timeout_s'.
  // Returns whether it got there.
  bool Flush(double timeout_s);
  // Fault injection: 'down' cuts the link at once (no close frame, as a radio
  // dropping out) and keeps it down; messages queue meanwhile. 'false'
  // reconnects. Thread-safe.
  void SetLinkDown(bool down);
  // Sends a close frame if connected and joins the I/O thread. Idempotent.
  void Stop();

  RobotLinkClientStats stats() const;
  // Called on the I/O thread with every text frame from the station.
  void set_on_station_frame(std::function<void(const std::string&)> callback);

 private:
  class Impl;
  std::shared_ptr<Impl> impl_;
  std::thread thread_;
};

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_CLIENT_ROBOT_LINK_CLIENT_H_
