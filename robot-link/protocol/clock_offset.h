// Estimates how a robot's clock relates to the station's from NTP-style
// exchanges (time_sync / time_reply, docs/robot-link.md 3.6). Pure: the
// caller passes all times in, Unix seconds.
//
// Each exchange gives an offset (station - robot) and a round trip; samples
// whose round trip is far above the best are dropped (queueing skews them).
// With three or more good samples spanning at least 4 s, a least-squares line
// offset(t) = a + rate * (t - t_ref) also follows a drifting clock (a cheap
// RTC, or a simulator running faster than real time); otherwise the best
// sample's offset is used as is.
#ifndef CANARY_ROBOT_LINK_PROTOCOL_CLOCK_OFFSET_H_
#define CANARY_ROBOT_LINK_PROTOCOL_CLOCK_OFFSET_H_

#include <cstddef>
#include <deque>
#include <optional>

namespace canary::robot_link {

class ClockOffsetEstimator {
 public:
  ClockOffsetEstimator() = default;
  explicit ClockOffsetEstimator(std::size_t max_samples)
      : max_samples_(max_samples) {}

  // t1, t4: station clock when the request left and the reply arrived;
  // t2, t3: robot clock when the request arrived and the reply left.
  // Exchanges with non-finite times or t4 < t1 are ignored. O(samples).
  void AddExchange(double t1_s, double t2_s, double t3_s, double t4_s);

  bool has_estimate() const { return has_estimate_; }
  // Station minus robot clock at station time 'station_s'.
  std::optional<double> OffsetAt(double station_s) const;
  // The station time of robot clock reading 'robot_s'.
  std::optional<double> ToStation(double robot_s) const;
  // Round trip of the best sample kept.
  std::optional<double> rtt_s() const;
  // d(offset)/dt: 0 for a clock that keeps pace, -9 for one running 10x.
  double rate() const { return rate_; }

 private:
  struct Sample {
    double station_s, offset_s, rtt_s;
  };
  void Refit();

  std::size_t max_samples_ = 8;
  std::deque<Sample> samples_;
  bool has_estimate_ = false;
  double ref_s_ = 0, offset_s_ = 0, rate_ = 0, best_rtt_s_ = 0;
};

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_PROTOCOL_CLOCK_OFFSET_H_
