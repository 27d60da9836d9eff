#include "server/link/link_registry.h"

#include <algorithm>
#include <utility>

namespace canary::server {
namespace {

// "ADDRESS:PORT" (IPv6 without brackets, as Asio prints it) to "ADDRESS";
// "" when the stream could not name its peer.
std::string AddressOf(const std::string& remote) {
  const auto colon = remote.rfind(':');
  if (colon == std::string::npos) return {};
  return remote.substr(0, colon);
}

// Addresses whose refused hellos are remembered at most; beyond, those
// with a full budget and nothing left to log are forgotten first.
constexpr std::size_t kMaxFailureAddresses = 4096;

}  // namespace

void LinkRegistry::Refill(Failures& f, SteadyTime now) const {
  const double refill_s =
      std::chrono::duration<double>(limits_.hello_failure_refill).count();
  const double elapsed_s =
      std::chrono::duration<double>(now - f.refilled).count();
  if (elapsed_s <= 0 || refill_s <= 0) return;
  f.budget = std::min(static_cast<double>(limits_.hello_failure_budget),
                      f.budget + elapsed_s / refill_s);
  f.refilled = now;
}

std::string LinkRegistry::Refusal(const std::string& address, ChannelKind kind,
                                  SteadyTime now) {
  MutexLock lock(mutex_);
  std::size_t same_kind = 0, waiting = 0;
  for (const auto& [id, link] : links_) {
    if (link.session.expired() || link.displaced || link.address != address)
      continue;
    if (link.kind == kind) ++same_kind;
    if (link.Waiting()) ++waiting;
  }
  std::string why;
  if (address.empty()) {
    // No per-address limit can apply.
  } else if (kind == ChannelKind::kLive) {
    if (same_kind >= limits_.max_dashboards_per_address) {
      why = "too many dashboards from " + address + " (" +
            std::to_string(limits_.max_dashboards_per_address) + ")";
    }
  } else if (same_kind >= limits_.max_robot_links_per_address) {
    why = "too many robot links from " + address + " (" +
          std::to_string(limits_.max_robot_links_per_address) + ")";
  } else if (waiting >= limits_.max_waiting_robot_links_per_address) {
    why = "too many robot links from " + address +
          " waiting for their hello (" +
          std::to_string(limits_.max_waiting_robot_links_per_address) + ")";
  } else if (auto it = failures_.find(address); it != failures_.end()) {
    Refill(it->second, now);
    if (it->second.budget < 1) {
      const auto wait = std::chrono::ceil<std::chrono::seconds>(
          limits_.hello_failure_refill * (1 - it->second.budget));
      why = "too many refused hellos from " + address + "; retry in " +
            std::to_string(wait.count()) + " s";
    }
  }
  if (!why.empty()) ++counters_.upgrades_refused;
  return why;
}

std::vector<std::shared_ptr<WebSocketSession>> LinkRegistry::Opened(
    const std::shared_ptr<WebSocketSession>& session, SteadyTime now) {
  Link link;
  link.session = session;
  link.address = AddressOf(session->remote());
  link.kind = session->kind();
  link.opened = now;
  std::vector<std::shared_ptr<WebSocketSession>> displaced;
  MutexLock lock(mutex_);
  if (link.kind == ChannelKind::kRobot) {
    std::size_t waiting = 0;
    std::unordered_map<std::string, std::size_t> per_address;
    for (const auto& [id, other] : links_) {
      if (!other.Waiting()) continue;
      ++waiting;
      ++per_address[other.address];
    }
    // Full: the address holding the most waiting links gives up its oldest.
    while (waiting >= limits_.max_waiting_robot_links && waiting > 0) {
      Link* victim = nullptr;
      std::size_t victim_count = 0;
      for (auto& [id, other] : links_) {
        if (!other.Waiting()) continue;
        const std::size_t count = per_address[other.address];
        const bool better =
            victim == nullptr || count > victim_count ||
            (count == victim_count && other.opened < victim->opened);
        if (better) {
          victim = &other;
          victim_count = count;
        }
      }
      if (victim == nullptr) break;
      victim->displaced = true;
      victim->hello_due.reset();
      --per_address[victim->address];
      --waiting;
      ++counters_.waiting_displaced;
      if (auto s = victim->session.lock()) displaced.push_back(std::move(s));
    }
    link.hello_due = now + (2 * waiting >= limits_.max_waiting_robot_links
                                ? limits_.hello_timeout_under_pressure
                                : limits_.hello_timeout);
  }
  links_[session->id()] = std::move(link);
  return displaced;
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

LinkRegistry::RefusalNote LinkRegistry::Refused(uint64_t session_id,
                                                SteadyTime now) {
  MutexLock lock(mutex_);
  ++counters_.hellos_refused;
  auto it = links_.find(session_id);
  if (it == links_.end()) return {true, 0};
  it->second.hello_due.reset();
  const std::string& address = it->second.address;
  if (address.empty()) return {true, 0};
  if (failures_.size() >= kMaxFailureAddresses && !failures_.count(address)) {
    // Full (many addresses guessing): those whose budget is whole again go,
    // then, if need be, the one logged longest ago (its unlogged count with
    // it: a summary is a courtesy, memory is not).
    for (auto f = failures_.begin(); f != failures_.end();) {
      Refill(f->second, now);
      const bool idle = f->second.budget >= limits_.hello_failure_budget;
      f = idle ? failures_.erase(f) : std::next(f);
    }
    while (failures_.size() >= kMaxFailureAddresses) {
      failures_.erase(std::min_element(
          failures_.begin(), failures_.end(), [](const auto& a, const auto& b) {
            return a.second.logged < b.second.logged;
          }));
    }
  }
  auto [f, fresh] = failures_.try_emplace(address);
  Failures& failures = f->second;
  if (fresh) {
    failures.budget = static_cast<double>(limits_.hello_failure_budget);
    failures.refilled = now;
  }
  Refill(failures, now);
  failures.budget = std::max(0.0, failures.budget - 1);
  if (!fresh && now - failures.logged < std::chrono::minutes(1)) {
    ++failures.unlogged;
    return {false, 0};
  }
  RefusalNote note{true, failures.unlogged};
  failures.unlogged = 0;
  failures.logged = now;
  return note;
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

LinkRegistry::Counters LinkRegistry::counters() const {
  MutexLock lock(mutex_);
  return counters_;
}

}  // namespace canary::server
