// What the 2-D and 3-D Kernel DM+V maps share (kernel_dmv.h,
// kernel_dmv_3d.h): the model's confidence and mean from a cell's sums,
// the NLPD sum, and the choice of suspected sources among peaks. Internal to
// mapping/gas.
#ifndef CANARY_MAPPING_GAS_KERNEL_DMV_DETAIL_H_
#define CANARY_MAPPING_GAS_KERNEL_DMV_DETAIL_H_

#include <algorithm>
#include <cmath>
#include <vector>

#include "mapping/gas/kernel_dmv.h"

namespace canary::mapping::kernel_dmv_detail {

inline constexpr double kPi = 3.14159265358979323846;
// Values beyond this could overflow the sums of a long mission.
inline constexpr double kMaxAbsValue = 1e15;

// The cell (or voxel) index of coordinate v_m along one axis.
inline int64_t FloorToCell(double v_m, double cell_m) {
  return static_cast<int64_t>(std::floor(v_m / cell_m));
}

// alpha = 1 - exp(-(Omega / sigma_Omega)^2).
inline double Confidence(double weight, double confidence_scale) {
  const double a = weight / confidence_scale;
  return 1 - std::exp(-a * a);
}

// m = alpha R / Omega + (1 - alpha) r0; r0 where no kernel reaches.
inline double MeanFromSums(double weight, double weighted, double r0,
                           double confidence_scale) {
  if (weight <= 0) return r0;
  const double alpha = Confidence(weight, confidence_scale);
  return alpha * weighted / weight + (1 - alpha) * r0;
}

// The variance map from each cell's confidence, weight and spread (the
// kernel-weighted squared residuals): v = alpha V / Omega + (1 - alpha) v0.
inline void FinishVariance(const std::vector<double>& confidence,
                           const std::vector<double>& weight,
                           const std::vector<double>& spread, double v0,
                           std::vector<double>* variance) {
  for (std::size_t k = 0; k < variance->size(); ++k) {
    const double alpha = confidence[k];
    (*variance)[k] =
        weight[k] > 0 ? alpha * spread[k] / weight[k] + (1 - alpha) * v0 : v0;
  }
}

// One test reading's term of the NLPD sum: log v + (r - m)^2 / v.
inline double NlpdTerm(double value, double mean, double variance,
                       double variance_floor) {
  const double v = std::max(variance_floor, variance);
  const double e = value - mean;
  return std::log(v) + e * e / v;
}
// NLPD = sum / 2n + log(2 pi) / 2 (the paper's Eq. 7).
inline double Nlpd(double sum, std::size_t n) {
  return sum / (2.0 * static_cast<double>(n)) + 0.5 * std::log(2 * kPi);
}

// The suspected sources among 'peaks' (each with .value): highest first,
// at most max_count, none within min_separation_m of a higher one (by
// distance2(a, b), squared metres), none whose excess over the background
// is under min_relative_excess of the highest's.
template <typename Spot, typename Distance2>
std::vector<Spot> SelectSources(std::vector<Spot> peaks,
                                const HotSpotOptions& options,
                                double background, Distance2 distance2) {
  std::stable_sort(
      peaks.begin(), peaks.end(),
      [](const Spot& a, const Spot& b) { return a.value > b.value; });
  std::vector<Spot> kept;
  const double sep2 = options.min_separation_m * options.min_separation_m;
  for (const Spot& p : peaks) {
    if (static_cast<int>(kept.size()) >= options.max_count) break;
    if (!kept.empty() &&
        p.value - background <
            options.min_relative_excess * (kept[0].value - background)) {
      break;  // Sorted: every later peak is lower still.
    }
    bool near = false;
    for (const Spot& q : kept) {
      if (distance2(p, q) < sep2) {
        near = true;
        break;
      }
    }
    if (!near) kept.push_back(p);
  }
  return kept;
}

}  // namespace canary::mapping::kernel_dmv_detail

#endif  // CANARY_MAPPING_GAS_KERNEL_DMV_DETAIL_H_
