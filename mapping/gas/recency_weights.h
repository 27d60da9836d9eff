// TD Kernel DM+V's time weights (Asadi & Lilienthal, ECMR 2015), shared by
// the 2-D and 3-D gas maps.
#ifndef CANARY_MAPPING_GAS_RECENCY_WEIGHTS_H_
#define CANARY_MAPPING_GAS_RECENCY_WEIGHTS_H_

#include <algorithm>
#include <cmath>

namespace canary::mapping {

// TD Kernel DM+V's weights phi = exp(-beta (t* - t)), t* the newest time.
// The maps store each reading's sums scaled by exp(beta (t - origin)), so
// a new reading never rescales old ones; when that exponent grows past
// kMaxStoredExponent the stored sums are rebased to the newest time.
class RecencyWeights {
 public:
  static constexpr double kMaxStoredExponent = 200;

  explicit RecencyWeights(double beta_per_s) : beta_(beta_per_s) {}
  bool enabled() const { return beta_ > 0; }
  // Notes a reading at t_s (first: the map's first reading). Returns the
  // factor every stored sum must be multiplied by now: 1 unless it rebased.
  double Observe(double t_s, bool first) {
    if (!enabled()) return 1;
    if (first) origin_s_ = newest_s_ = t_s;
    newest_s_ = std::max(newest_s_, t_s);
    if (beta_ * (newest_s_ - origin_s_) <= kMaxStoredExponent) return 1;
    const double f = std::exp(-beta_ * (newest_s_ - origin_s_));
    origin_s_ = newest_s_;
    return f;
  }
  // The stored scale of a reading at t_s.
  double StoredScale(double t_s) const {
    return enabled() ? std::exp(beta_ * (t_s - origin_s_)) : 1;
  }
  // Stored sums times this are the sums at the newest time.
  double ToNewest() const { return enabled() ? 1 / StoredScale(newest_s_) : 1; }
  // phi of a reading at t_s.
  double Phi(double t_s) const {
    return enabled() ? std::exp(-beta_ * (newest_s_ - t_s)) : 1;
  }

 private:
  double beta_ = 0;
  double origin_s_ = 0;
  double newest_s_ = 0;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_RECENCY_WEIGHTS_H_
