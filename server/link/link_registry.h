// The WebSockets open on the station's port, robot links and dashboards,
// and which robot links have not been welcomed yet: the limits an upgrade
// meets before anything is authenticated (server/link/link_limits.h), the
// hello deadline, and the budget of refused hellos per address.
//
// Thread-safe: the network threads open, close and refuse links, the
// pipeline welcomes them and closes the silent ones. Each call is O(open
// links + addresses seen) at most, under one lock held for the call only.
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
#include "server/link/link_limits.h"
#include "server/net/websocket_session.h"

namespace canary::server {

class LinkRegistry {
 public:
  using SteadyTime = std::chrono::steady_clock::time_point;

  explicit LinkRegistry(LinkLimits limits = {}) : limits_(limits) {}

  const LinkLimits& limits() const { return limits_; }

  // Why an upgrade of 'kind' from 'address' (no port; "" when unknown, which
  // no per-address limit applies to) must be refused at 'now' (steady
  // clock), or "". The station-wide pool of waiting robot links refuses
  // nobody: see Opened.
  std::string Refusal(const std::string& address, ChannelKind kind,
                      SteadyTime now) CANARY_EXCLUDES(mutex_);

  // A session finished its WebSocket handshake at 'now'. A robot link's
  // hello deadline starts (a shorter one when half the waiting places are
  // taken). Returns the waiting links it displaces when the station-wide
  // pool is full, for the caller to close; they no longer count.
  std::vector<std::shared_ptr<WebSocketSession>> Opened(
      const std::shared_ptr<WebSocketSession>& session, SteadyTime now)
      CANARY_EXCLUDES(mutex_);
  void Closed(uint64_t session_id) CANARY_EXCLUDES(mutex_);

  // The robot link's hello was accepted: no longer counted as waiting.
  void Welcomed(uint64_t session_id) CANARY_EXCLUDES(mutex_);

  // What the log should say of a refused hello: once per address a minute,
  // with how many others were refused meanwhile.
  struct RefusalNote {
    bool log = false;
    std::size_t unlogged_before = 0;  // Refused since the last line.
  };
  // Its hello was refused at 'now' and it is being closed: no deadline any
  // more, but it counts as waiting until it has closed; one of its
  // address's budget of refused hellos is spent.
  RefusalNote Refused(uint64_t session_id, SteadyTime now)
      CANARY_EXCLUDES(mutex_);

  // The robot links whose hello deadline passed by 'now', each returned
  // once, to be closed by the caller.
  std::vector<std::shared_ptr<WebSocketSession>> TakeSilent(SteadyTime now)
      CANARY_EXCLUDES(mutex_);

  // Every session still open (to say goodbye at shutdown).
  std::vector<std::shared_ptr<WebSocketSession>> Open() const
      CANARY_EXCLUDES(mutex_);
  std::size_t open() const CANARY_EXCLUDES(mutex_);

  // Since start, for /api/health: upgrades refused by these limits, waiting
  // links displaced by newer ones, hellos refused.
  struct Counters {
    uint64_t upgrades_refused = 0;
    uint64_t waiting_displaced = 0;
    uint64_t hellos_refused = 0;
  };
  Counters counters() const CANARY_EXCLUDES(mutex_);

 private:
  struct Link {
    std::weak_ptr<WebSocketSession> session;
    std::string address;  // Without the port.
    ChannelKind kind = ChannelKind::kLive;
    SteadyTime opened;
    bool welcomed = false;
    bool displaced = false;  // Closed for a newer link: counts no more.
    // The hello deadline (robot links, until welcomed or refused).
    std::optional<SteadyTime> hello_due;
    bool Waiting() const {
      return kind == ChannelKind::kRobot && !welcomed && !displaced &&
             !session.expired();
    }
  };
  // Refused hellos from one address.
  struct Failures {
    double budget = 0;  // Refused hellos it may still have.
    SteadyTime refilled;
    SteadyTime logged;  // The last log line about it.
    std::size_t unlogged = 0;
  };
  // 'f''s budget as of 'now'.
  void Refill(Failures& f, SteadyTime now) const;

  const LinkLimits limits_;
  mutable Mutex mutex_;
  std::unordered_map<uint64_t, Link> links_ CANARY_GUARDED_BY(mutex_);
  std::unordered_map<std::string, Failures> failures_ CANARY_GUARDED_BY(mutex_);
  Counters counters_ CANARY_GUARDED_BY(mutex_);
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_LINK_REGISTRY_H_
