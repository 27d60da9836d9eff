// The clocks a core service reads, behind one interface so its tests run on
// a clock they move themselves (no sleeping, no flaky deadlines).
#ifndef CANARY_SERVER_CORE_CLOCK_H_
#define CANARY_SERVER_CORE_CLOCK_H_

#include <chrono>

#include "common/time.h"
#include "server/core/wall_clock.h"

namespace canary::server {

class Clock {
 public:
  virtual ~Clock() = default;
  // UTC: what the station stamps on records and audits.
  virtual Time Now() const = 0;
  // Monotonic: timeouts and rates, unmoved by a wall-clock step.
  virtual std::chrono::steady_clock::time_point SteadyNow() const = 0;
};

class SystemClock final : public Clock {
 public:
  Time Now() const override { return server::Now(); }
  std::chrono::steady_clock::time_point SteadyNow() const override {
    return std::chrono::steady_clock::now();
  }
};

// Moves only when told: both clocks advance together.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(Time start = FromUnixSeconds(1.8e9)) : now_(start) {}
  Time Now() const override { return now_; }
  std::chrono::steady_clock::time_point SteadyNow() const override {
    return steady_;
  }
  void Advance(std::chrono::nanoseconds d) {
    now_ += d;
    steady_ += d;
  }
  // A wall-clock step (NTP, an operator): the steady clock does not move.
  void StepWallClock(std::chrono::nanoseconds d) { now_ += d; }

 private:
  Time now_;
  std::chrono::steady_clock::time_point steady_{std::chrono::hours(1)};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_CLOCK_H_
