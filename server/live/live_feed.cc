#include "server/live/live_feed.h"

#include <utility>

namespace canary::server {

void LiveFeed::Add(const std::shared_ptr<WebSocketSession>& session) {
  sessions_[session->id()] = session;
  session->CountDropsIn(dropped_);
}

void LiveFeed::Remove(uint64_t session_id) {
  sessions_.erase(session_id);
  resynced_.erase(session_id);
}

void LiveFeed::Broadcast(std::string frame, bool must_deliver, bool urgent) {
  if (sessions_.empty()) return;
  auto shared = std::make_shared<const std::string>(std::move(frame));
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (auto s = it->second.lock()) {
      s->Send(shared, must_deliver, urgent);
      ++it;
    } else {
      resynced_.erase(it->first);
      it = sessions_.erase(it);
    }
  }
}

std::vector<std::shared_ptr<WebSocketSession>> LiveFeed::TakeLagging(
    std::chrono::steady_clock::time_point now,
    std::chrono::steady_clock::duration min_interval) {
  std::vector<std::shared_ptr<WebSocketSession>> lagging;
  for (const auto& [id, weak] : sessions_) {
    auto s = weak.lock();
    if (!s) continue;
    if (const auto last = resynced_.find(id);
        last != resynced_.end() && now - last->second < min_interval) {
      continue;  // Its flag stays set for its turn.
    }
    if (!s->TakeResyncNeeded()) continue;
    resynced_[id] = now;
    lagging.push_back(std::move(s));
  }
  return lagging;
}

LiveFeed::Losing LiveFeed::TakeLosing() {
  Losing out;
  std::unordered_map<uint64_t, uint64_t> seen;
  for (const auto& [id, weak] : sessions_) {
    auto s = weak.lock();
    if (!s) continue;
    const uint64_t dropped = s->dropped_frames();
    const auto before = dropped_seen_.find(id);
    ++out.of;
    if (dropped > (before == dropped_seen_.end() ? 0 : before->second))
      ++out.losing;
    seen[id] = dropped;
  }
  dropped_seen_ = std::move(seen);
  return out;
}

std::vector<std::shared_ptr<WebSocketSession>> LiveFeed::Sessions() const {
  std::vector<std::shared_ptr<WebSocketSession>> open;
  open.reserve(sessions_.size());
  for (const auto& [id, weak] : sessions_) {
    if (auto s = weak.lock()) open.push_back(std::move(s));
  }
  return open;
}

}  // namespace canary::server
