// The dashboards watching /live, and every frame that goes to all of them.
// A dashboard is its WebSocketSession (server/net): bounded queue, one
// write in flight, droppable frames shed for a slow client and must-deliver
// ones (alarms) kept. The feed holds the sessions weakly: a closed
// dashboard leaves by Remove or, if its close was missed, at the next
// broadcast.
//
// Not thread-safe: one thread owns it (the station's pipeline). Sending is
// cheap (a frame is queued once per session, shared between them).
#ifndef CANARY_SERVER_LIVE_LIVE_FEED_H_
#define CANARY_SERVER_LIVE_LIVE_FEED_H_

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "server/net/websocket_session.h"

namespace canary::server {

class LiveFeed {
 public:
  // A dashboard joins (after its snapshot is queued, or before: frames keep
  // their order per session either way).
  void Add(const std::shared_ptr<WebSocketSession>& session);
  void Remove(uint64_t session_id);

  // Queues 'frame' to every dashboard ('urgent': ahead of queued state,
  // WebSocketSession::Send). O(dashboards); the frame is copied once, not
  // per dashboard.
  void Broadcast(std::string frame, bool must_deliver, bool urgent = false);

  // The dashboards that lost droppable frames since they were last taken:
  // their map and trails have holes, and each is to be sent the full state
  // again (which the dashboard takes as a reset). A dashboard taken less
  // than 'min_interval' before 'now' (steady clock) waits for its turn:
  // resending everything to a dashboard that cannot keep up only makes it
  // (and the station, which builds the state) fall further behind.
  std::vector<std::shared_ptr<WebSocketSession>> TakeLagging(
      std::chrono::steady_clock::time_point now,
      std::chrono::steady_clock::duration min_interval);

  // How many of the dashboards lost frames since the last call, and how
  // many there are: many of them at once means the station (or the machine)
  // cannot keep up, one means that one's link is slow. O(dashboards).
  struct Losing {
    std::size_t losing = 0;
    std::size_t of = 0;
  };
  Losing TakeLosing();

  // Every dashboard still open (to close those whose login ended, to send
  // everyone a new snapshot).
  std::vector<std::shared_ptr<WebSocketSession>> Sessions() const;

  // Frames dropped for every dashboard that joined, since the feed began:
  // cumulative, also over those that have left. Any thread.
  uint64_t dropped_frames() const { return dropped_->load(); }
  std::size_t size() const { return sessions_.size(); }
  bool empty() const { return sessions_.empty(); }

 private:
  std::unordered_map<uint64_t, std::weak_ptr<WebSocketSession>> sessions_;
  // Each dashboard's dropped frames at the last TakeLosing.
  std::unordered_map<uint64_t, uint64_t> dropped_seen_;
  // When each dashboard was last taken as lagging.
  std::unordered_map<uint64_t, std::chrono::steady_clock::time_point> resynced_;
  // Each session adds its drops here itself, on its strand.
  const std::shared_ptr<std::atomic<uint64_t>> dropped_ =
      std::make_shared<std::atomic<uint64_t>>(0);
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LIVE_LIVE_FEED_H_
