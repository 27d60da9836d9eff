// How long a password guess must wait: growing delays instead of a lockout,
// so that brute force is slowed to a crawl while a known user is never shut
// out for long (NIST SP 800-63B § 5.2.2; OWASP's authentication guidance).
//
// Three tiers, each counting failures and starting to delay once its free
// failures are spent; each further failure doubles the delay, up to a cap:
// - one account from one address (a guesser at one machine);
// - one address, any account (password spraying from one machine);
// - one account from anywhere (a guesser with many addresses). Its count
//   for a real account lives in the account's record (so an admin's unlock
//   on the console reaches a running station); this class keeps it for
//   names that have no account, so both look the same.
// A try during a delay is refused without checking the password, and does
// not count. Pure and single-threaded: AuthService holds it under its lock.
// Memory: at most max_keys entries per tier; idle ones are forgotten first.
#ifndef CANARY_SERVER_AUTH_LOGIN_THROTTLE_H_
#define CANARY_SERVER_AUTH_LOGIN_THROTTLE_H_

#include <chrono>
#include <cstddef>
#include <string>
#include <unordered_map>

#include "common/time.h"

namespace canary::server {

struct ThrottleTier {
  int free_failures = 5;
  double first_delay_s = 30;
  double max_delay_s = 15 * 60;
};

struct LoginThrottleOptions {
  ThrottleTier account_at_address{5, 30, 15 * 60};
  ThrottleTier address{20, 30, 15 * 60};
  ThrottleTier account{20, 5, 60};
  // A key whose last failure is this old, and whose delay is over, is
  // forgotten (its count starts again).
  double forget_after_s = 24 * 3600;
  std::size_t max_keys = 10000;
};

inline Time After(Time t, double seconds) {
  return t + std::chrono::duration_cast<std::chrono::nanoseconds>(
                 std::chrono::duration<double>(seconds));
}
inline double SecondsBetween(Time from, Time to) {
  return std::chrono::duration<double>(to - from).count();
}

// The wait after 'failures' counted failures in 'tier': 0 while free, then
// first_delay_s doubled for each failure beyond, at most max_delay_s.
double ThrottleDelayS(const ThrottleTier& tier, int failures);

class LoginThrottle {
 public:
  enum class Tier { kNone, kAccountAtAddress, kAddress, kAccount };
  struct Wait {
    double seconds = 0;  // 0: the try may go ahead.
    Tier tier = Tier::kNone;
  };

  explicit LoginThrottle(LoginThrottleOptions options = {})
      : options_(options) {}
  const LoginThrottleOptions& options() const { return options_; }

  // How long a try for 'account' from 'address' must still wait at 'now'
  // (the longest of the tiers this class keeps; the account tier only for
  // names marked unknown). O(1).
  Wait Check(const std::string& account, const std::string& address,
             bool unknown_account, Time now) const;
  // A wrong password (or an unknown name) from 'address' at 'now'.
  void Failed(const std::string& account, const std::string& address,
              bool unknown_account, Time now);
  // The right password: that account's failures from that address are
  // forgotten (the address's are not: a guesser with one account of its
  // own could otherwise reset them).
  void Succeeded(const std::string& account, const std::string& address);
  // An admin's unlock: every delay of 'account', from every address.
  void Forget(const std::string& account);
  // When the last of 'account''s delays from any address ends (for the
  // admin's list); the epoch when none is running.
  Time DelayedUntil(const std::string& account, Time now) const;

 private:
  struct Entry {
    int failures = 0;
    Time last{};
    Time until{};  // No try before this.
  };
  using Entries = std::unordered_map<std::string, Entry>;
  void Count(Entries& entries, const std::string& key, const ThrottleTier& tier,
             Time now);
  double Remaining(const Entries& entries, const std::string& key,
                   Time now) const;
  void Prune(Entries& entries, Time now) const;

  const LoginThrottleOptions options_;
  Entries pairs_;      // Keyed "ADDRESS\nACCOUNT".
  Entries addresses_;  // Keyed by address.
  Entries unknown_;    // Names without an account.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_AUTH_LOGIN_THROTTLE_H_
