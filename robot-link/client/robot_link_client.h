// Robot-side client of robot link protocol 1 (docs/robot-link.md): the
// library the simulator uses and a real robot would link. Owns one WebSocket
// to the station on its own I/O thread; Send() is thread-safe and never
// blocks on the network. On a dropped link it reconnects with backoff, says
// hello again and resends what the station has not acknowledged.
//
// Three lanes, written in this order: control (hello, heartbeat, time
// replies), reliable (gas readings, warnings, command states: kept in the
// outbox until acknowledged, on disk when a state directory is given), bulk
// (everything else: bounded, newest replaces oldest per type and sensor,
// dropped when stale). Sequence numbers of bulk messages are given when they
// are written, so a reliable message that overtakes them keeps the order the
// station requires.
#ifndef CANARY_ROBOT_LINK_CLIENT_ROBOT_LINK_CLIENT_H_
#define CANARY_ROBOT_LINK_CLIENT_ROBOT_LINK_CLIENT_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/result.h"
#include "robot-link/protocol/codec.h"
#include "robot-link/protocol/messages.h"

namespace canary::robot_link {

struct WsUrl {
  std::string host;  // A name or an IP address (IPv6 without brackets).
  std::string port;
  std::string path;
  bool tls = false;  // wss://
};
// Parses "ws://HOST[:PORT][/PATH]" (port 80) and "wss://HOST[:PORT][/PATH]"
// (TLS, port 443); the path defaults to "/robot". An IPv6 address goes in
// brackets: "wss://[fd00::1]:8443".
Result<WsUrl> ParseWsUrl(std::string_view url);
// "ws://HOST:PORT/PATH" or "wss://..." again, for logs.
std::string FormatWsUrl(const WsUrl& url);

struct RobotLinkClientOptions {
  WsUrl station{"127.0.0.1", "8080", "/robot", false};
  // wss:// only: the PEM file of the certificates to trust for the station
  // (its CA's, or for a station with a self-signed certificate that
  // certificate itself, which pins it); empty trusts the system's default
  // CAs. The station's certificate is always verified, and must name the
  // URL's host (DNS name or IP address); a link that fails verification is
  // never used, it is retried with the usual backoff. Given for a ws://
  // station, Start() refuses (a pinned certificate expects TLS).
  std::string ca_file;
  std::string robot_id;
  // Sent on every connection. Its boot_id is filled in by the client (from
  // the state directory, or fresh per process without one).
  Hello hello;
  // Where the outbox and the sequence counter live, so they survive a
  // restart of the robot's software; empty keeps them in memory only.
  // Created if missing. One client per directory.
  std::string state_dir;
  // fsync each outbox append (a warning survives a power cut). Costs one
  // disk flush per reliable message.
  bool fsync_outbox = true;
  std::size_t max_outbox_messages = 65536;
  std::size_t max_outbox_bytes = 64 << 20;
  std::size_t max_bulk_messages = 256;  // Queued bulk data, not yet written.
  std::size_t max_bulk_bytes = 16 << 20;
  double max_bulk_age_s = 2.0;     // Older bulk data is not worth sending.
  double heartbeat_after_s = 2.0;  // Of silence.
  // The robot's clock (for heartbeats and time replies); system clock if
  // empty. The simulator passes its simulated clock.
  std::function<Time()> clock;
  double reconnect_delay_s = 1.0;  // First retry; doubles per failure, +-20 %.
  double max_reconnect_delay_s = 8.0;
  double connect_timeout_s = 5.0;
  // The local address to connect from (a robot with several interfaces, or
  // a load test spreading its robots over 127.0.0.0/8); empty: the
  // system's choice. The station's first resolved address is used then.
  std::string local_address;
  // Fault injection for tests and the simulator: the probability that a
  // queued message is thrown away instead of sent (a lossy radio), seeded.
  double drop_probability = 0;
  uint64_t fault_seed = 1;
};

struct RobotLinkClientStats {
  uint64_t sent = 0;             // Messages written to the socket.
  uint64_t dropped = 0;          // Bulk replaced, dropped or stale.
  uint64_t errors_received = 0;  // Error frames from the station.
  uint64_t connects = 0;
  uint64_t fault_dropped = 0;  // Thrown away by drop_probability.
  uint64_t unacked = 0;  // Reliable messages the station has not acknowledged.
  uint64_t outbox_dropped = 0;  // Reliable messages lost to a full outbox.
  uint64_t outbox_loaded = 0;   // Read back from the state directory.
  uint64_t auth_failures = 0;   // auth_failed errors from the station.
  uint64_t commands_received = 0;
  uint64_t storage_errors = 0;  // State directory writes that failed.
  // TLS handshakes that failed because the station's certificate did not
  // verify (untrusted, expired, another host's).
  uint64_t tls_verify_failures = 0;
  bool connected = false;
  std::string boot_id;
};

class RobotLinkClient {
 public:
  explicit RobotLinkClient(RobotLinkClientOptions options);
  ~RobotLinkClient();  // Stops.
  RobotLinkClient(const RobotLinkClient&) = delete;
  RobotLinkClient& operator=(const RobotLinkClient&) = delete;

  // Loads the state directory (outbox, sequence counter, boot id), starts the
  // I/O thread and the first connection attempt. A state directory that
  // cannot be used, or a ca_file that cannot be loaded, is an error (nothing
  // is started).
  Status Start();
  // Queues 'payload' stamped 'stamp' (robot clock). Thread-safe; ignored
  // after Stop(). Reliable payloads get their sequence number now and are in
  // the outbox (appended to the state directory, fsynced if so configured)
  // when this returns, which costs that disk write; bulk ones get theirs when
  // written.
  void Send(Payload payload, Time stamp);
  // Waits until everything queued is written, every reliable message is
  // acknowledged and the link is up, at most 'timeout_s'. Returns whether it
  // got there.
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
  // Called on the I/O thread with each command the station sends (a resend
  // after a reconnect too: answer it with the command's current state). Set
  // before Start(). Answer with Send(CommandStateReport{...}).
  void set_on_command(std::function<void(const Command&)> callback);

 private:
  class Impl;
  std::shared_ptr<Impl> impl_;
  std::thread thread_;
};

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_CLIENT_ROBOT_LINK_CLIENT_H_
