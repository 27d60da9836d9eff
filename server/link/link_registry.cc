#include "server/link/link_registry.h"

#include <utility>

namespace canary::server {

std::string LinkRegistry::Refusal(const std::string& address,
                                  ChannelKind kind) const {
  MutexLock lock(mutex_);
  std::size_t unwelcomed = 0, from_address = 0;
  for (const auto& [id, link] : links_) {
    if (link.session.expired()) continue;
    if (link.kind == ChannelKind::kRobot && !link.welcomed) ++unwelcomed;
    if (link.remote.compare(0, link.remote.rfind(':'), address) == 0)
      ++from_address;
  }
  if (kind == ChannelKind::kRobot &&
      unwelcomed >= limits_.max_unwelcomed_robot_links) {
    return "too many robot links waiting for their hello (" +
           std::to_string(limits_.max_unwelcomed_robot_links) + ")";
  }
  if (!address.empty() && from_address >= limits_.max_websockets_per_address) {
    return "too many WebSockets from " + address + " (" +
           std::to_string(limits_.max_websockets_per_address) + ")";
  }
  return {};
}

void LinkRegistry::Opened(const std::shared_ptr<WebSocketSession>& session,
                          SteadyTime now) {
  Link link;
  link.session = session;
  link.remote = session->remote();
  link.kind = session->kind();
  if (link.kind == ChannelKind::kRobot)
    link.hello_due = now + limits_.hello_timeout;
  MutexLock lock(mutex_);
  links_[session->id()] = std::move(link);
}

void LinkRegistry::Closed(uint64_t session_id) {
  MutexLock lock(mutex_);
  links_.erase(session_id);
}

void LinkRegistry::Welcomed(uint64_t session_id) {
  MutexLock lock(mutex_);
  if (auto it = links_.find(session_id); it != links_.end()) {
    it->second.welcomed = true;
    it->second.hello_due.reset();
  }
}

void LinkRegistry::Refused(uint64_t session_id) {
  MutexLock lock(mutex_);
  if (auto it = links_.find(session_id); it != links_.end())
    it->second.hello_due.reset();
}

std::vector<std::shared_ptr<WebSocketSession>> LinkRegistry::TakeSilent(
    SteadyTime now) {
  std::vector<std::shared_ptr<WebSocketSession>> silent;
  MutexLock lock(mutex_);
  for (auto& [id, link] : links_) {
    if (!link.hello_due || now < *link.hello_due) continue;
    link.hello_due.reset();
    if (auto s = link.session.lock()) silent.push_back(std::move(s));
  }
  return silent;
}

std::vector<std::shared_ptr<WebSocketSession>> LinkRegistry::Open() const {
  std::vector<std::shared_ptr<WebSocketSession>> open;
  MutexLock lock(mutex_);
  for (const auto& [id, link] : links_) {
    if (auto s = link.session.lock()) open.push_back(std::move(s));
  }
  return open;
}

std::size_t LinkRegistry::open() const {
  MutexLock lock(mutex_);
  std::size_t n = 0;
  for (const auto& [id, link] : links_) n += link.session.expired() ? 0 : 1;
  return n;
}

}  // namespace canary::server
