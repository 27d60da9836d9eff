// The WebSockets open on the station's port, robot links and dashboards,
// and which robot links have not been welcomed yet: the limits an upgrade
// meets before anything is authenticated, and the hello deadline.
//
// Thread-safe: the network threads open, close and refuse links, the
// pipeline welcomes them and closes the silent ones. Each call is O(open
// links) at most, under one lock held for the call only.
#ifndef CANARY_SERVER_LINK_LINK_REGISTRY_H_
#define CANARY_SERVER_LINK_LINK_REGISTRY_H_

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "server/net/websocket_session.h"

namespace canary::server {

struct LinkLimits {
  // Robot links not yet welcomed, station-wide (each holds little: small
  // frames, two messages in flight, until its hello).
  std::size_t max_unwelcomed_robot_links = 32;
  // WebSockets of both kinds from one address (a NAT gateway or a radio
  // bridge may front a whole fleet).
  std::size_t max_websockets_per_address = 64;
  // A robot link with no accepted or refused hello by then is closed.
  std::chrono::steady_clock::duration hello_timeout = std::chrono::seconds(10);
};

class LinkRegistry {
 public:
  using SteadyTime = std::chrono::steady_clock::time_point;

  explicit LinkRegistry(LinkLimits limits = {}) : limits_(limits) {}

  const LinkLimits& limits() const { return limits_; }

  // Why an upgrade of 'kind' from 'address' (no port; "" when unknown, which
  // no per-address limit applies to) must be refused now, or "".
  std::string Refusal(const std::string& address, ChannelKind kind) const
      CANARY_EXCLUDES(mutex_);

  // A session finished its WebSocket handshake at 'now' (steady clock). A
  // robot link's hello deadline starts.
  void Opened(const std::shared_ptr<WebSocketSession>& session, SteadyTime now)
      CANARY_EXCLUDES(mutex_);
  void Closed(uint64_t session_id) CANARY_EXCLUDES(mutex_);

  // The robot link's hello was accepted: no longer counted as waiting.
  void Welcomed(uint64_t session_id) CANARY_EXCLUDES(mutex_);
  // Its hello was refused and it is being closed: no deadline any more, but
  // it counts as waiting until it has closed.
  void Refused(uint64_t session_id) CANARY_EXCLUDES(mutex_);

  // The robot links whose hello deadline passed by 'now', each returned
  // once, to be closed by the caller.
  std::vector<std::shared_ptr<WebSocketSession>> TakeSilent(SteadyTime now)
      CANARY_EXCLUDES(mutex_);

  // Every session still open (to say goodbye at shutdown).
  std::vector<std::shared_ptr<WebSocketSession>> Open() const
      CANARY_EXCLUDES(mutex_);
  std::size_t open() const CANARY_EXCLUDES(mutex_);

 private:
  struct Link {
    std::weak_ptr<WebSocketSession> session;
    std::string remote;  // "ADDRESS:PORT".
    ChannelKind kind = ChannelKind::kLive;
    bool welcomed = false;
    // The hello deadline (robot links, until welcomed or refused).
    std::optional<SteadyTime> hello_due;
  };

  const LinkLimits limits_;
  mutable Mutex mutex_;
  std::unordered_map<uint64_t, Link> links_ CANARY_GUARDED_BY(mutex_);
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_LINK_REGISTRY_H_
