#include "robot-link/protocol/clock_offset.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace canary::robot_link {

void ClockOffsetEstimator::AddExchange(double t1_s, double t2_s, double t3_s,
                                       double t4_s) {
  if (!std::isfinite(t1_s) || !std::isfinite(t2_s) || !std::isfinite(t3_s) ||
      !std::isfinite(t4_s) || t4_s < t1_s) {
    return;
  }
  const double offset_s = ((t1_s - t2_s) + (t4_s - t3_s)) / 2;
  const double rtt_s = std::max(0.0, (t4_s - t1_s) - (t3_s - t2_s));
  samples_.push_back({(t1_s + t4_s) / 2, offset_s, rtt_s});
  if (samples_.size() > max_samples_) samples_.pop_front();
  Refit();
}

void ClockOffsetEstimator::Refit() {
  double min_rtt = samples_.front().rtt_s;
  for (const auto& s : samples_) min_rtt = std::min(min_rtt, s.rtt_s);
  std::vector<Sample> good;
  for (const auto& s : samples_) {
    if (s.rtt_s <= 2 * min_rtt + 0.01) good.push_back(s);
  }
  has_estimate_ = true;
  best_rtt_s_ = min_rtt;
  const double span_s = good.back().station_s - good.front().station_s;
  if (good.size() >= 3 && span_s >= 4) {
    double mean_t = 0, mean_o = 0;
    for (const auto& s : good) {
      mean_t += s.station_s;
      mean_o += s.offset_s;
    }
    mean_t /= static_cast<double>(good.size());
    mean_o /= static_cast<double>(good.size());
    double stt = 0, sto = 0;
    for (const auto& s : good) {
      stt += (s.station_s - mean_t) * (s.station_s - mean_t);
      sto += (s.station_s - mean_t) * (s.offset_s - mean_o);
    }
    ref_s_ = mean_t;
    offset_s_ = mean_o;
    rate_ = stt > 0 ? sto / stt : 0;
    // A robot clock running backwards or stopped (rate >= 1) is broken, not
    // drifting: fall back to the best single sample.
    if (rate_ < 0.99) return;
  }
  const auto best = std::min_element(
      good.begin(), good.end(),
      [](const Sample& a, const Sample& b) { return a.rtt_s < b.rtt_s; });
  ref_s_ = best->station_s;
  offset_s_ = best->offset_s;
  rate_ = 0;
}

std::optional<double> ClockOffsetEstimator::OffsetAt(double station_s) const {
  if (!has_estimate_) return std::nullopt;
  return offset_s_ + rate_ * (station_s - ref_s_);
}

std::optional<double> ClockOffsetEstimator::ToStation(double robot_s) const {
  if (!has_estimate_) return std::nullopt;
  // T = robot + offset(T), offset linear in T.
  return (robot_s + offset_s_ - rate_ * ref_s_) / (1 - rate_);
}

std::optional<double> ClockOffsetEstimator::rtt_s() const {
  if (!has_estimate_) return std::nullopt;
  return best_rtt_s_;
}

}  // namespace canary::robot_link
