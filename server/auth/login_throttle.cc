#include "server/auth/login_throttle.h"

#include <algorithm>
#include <cmath>

namespace canary::server {
namespace {

std::string PairKey(const std::string& account, const std::string& address) {
  return address + "\n" + account;
}

}  // namespace

double ThrottleDelayS(const ThrottleTier& tier, int failures) {
  if (failures < tier.free_failures) return 0;
  const int doublings = std::min(failures - tier.free_failures, 60);
  return std::min(tier.max_delay_s,
                  tier.first_delay_s * std::ldexp(1.0, doublings));
}

double LoginThrottle::Remaining(const Entries& entries, const std::string& key,
                                Time now) const {
  const auto it = entries.find(key);
  if (it == entries.end() || it->second.until <= now) return 0;
  return SecondsBetween(now, it->second.until);
}

LoginThrottle::Wait LoginThrottle::Check(const std::string& account,
                                         const std::string& address,
                                         bool unknown_account, Time now) const {
  Wait wait;
  const auto consider = [&](double s, Tier tier) {
    if (s > wait.seconds) wait = {s, tier};
  };
  consider(Remaining(pairs_, PairKey(account, address), now),
           Tier::kAccountAtAddress);
  consider(Remaining(addresses_, address, now), Tier::kAddress);
  if (unknown_account)
    consider(Remaining(unknown_, account, now), Tier::kAccount);
  return wait;
}

void LoginThrottle::Prune(Entries& entries, Time now) const {
  if (entries.size() < options_.max_keys) return;
  for (auto it = entries.begin(); it != entries.end();) {
    const bool idle =
        it->second.until <= now &&
        SecondsBetween(it->second.last, now) > options_.forget_after_s;
    it = idle ? entries.erase(it) : std::next(it);
  }
  // Still full (a flood of fresh keys): the oldest goes.
  while (entries.size() >= options_.max_keys) {
    auto oldest = std::min_element(entries.begin(), entries.end(),
                                   [](const auto& a, const auto& b) {
                                     return a.second.last < b.second.last;
                                   });
    entries.erase(oldest);
  }
}

void LoginThrottle::Count(Entries& entries, const std::string& key,
                          const ThrottleTier& tier, Time now) {
  auto it = entries.find(key);
  if (it == entries.end()) {
    Prune(entries, now);
    it = entries.emplace(key, Entry{}).first;
  } else if (it->second.until <= now &&
             SecondsBetween(it->second.last, now) > options_.forget_after_s) {
    it->second = Entry{};
  }
  Entry& e = it->second;
  ++e.failures;
  e.last = now;
  e.until = After(now, ThrottleDelayS(tier, e.failures));
}

void LoginThrottle::Failed(const std::string& account,
                           const std::string& address, bool unknown_account,
                           Time now) {
  Count(pairs_, PairKey(account, address), options_.account_at_address, now);
  Count(addresses_, address, options_.address, now);
  if (unknown_account) Count(unknown_, account, options_.account, now);
}

void LoginThrottle::Succeeded(const std::string& account,
                              const std::string& address) {
  pairs_.erase(PairKey(account, address));
}

void LoginThrottle::Forget(const std::string& account) {
  const std::string suffix = "\n" + account;
  for (auto it = pairs_.begin(); it != pairs_.end();) {
    const std::string& k = it->first;
    const bool of_account =
        k.size() >= suffix.size() &&
        k.compare(k.size() - suffix.size(), suffix.size(), suffix) == 0;
    it = of_account ? pairs_.erase(it) : std::next(it);
  }
  unknown_.erase(account);
}

Time LoginThrottle::DelayedUntil(const std::string& account, Time now) const {
  Time until{};
  const std::string suffix = "\n" + account;
  for (const auto& [k, e] : pairs_) {
    if (e.until <= now || k.size() < suffix.size() ||
        k.compare(k.size() - suffix.size(), suffix.size(), suffix) != 0)
      continue;
    until = std::max(until, e.until);
  }
  return until;
}

}  // namespace canary::server
