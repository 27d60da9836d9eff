#include "mapping/gas/reference_comparison.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

namespace canary::mapping {
namespace {

Status CheckSeries(const std::vector<TimedValue>& s, const char* name) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (!std::isfinite(s[i].t_s) || !std::isfinite(s[i].value)) {
      return MakeError("bad_reference_data", std::string(name) + " sample " +
                                                 std::to_string(i + 1) +
                                                 " is not finite");
    }
    if (i > 0 && s[i].t_s < s[i - 1].t_s) {
      return MakeError("bad_reference_data",
                       std::string(name) + " samples are not in time order");
    }
  }
  return OkStatus();
}

// The reference at time t, interpolated between samples at most max_gap_s
// apart (or a sample at t itself).
std::optional<double> ReferenceAt(const std::vector<TimedValue>& ref, double t,
                                  double max_gap_s) {
  const auto it = std::lower_bound(
      ref.begin(), ref.end(), t,
      [](const TimedValue& v, double time) { return v.t_s < time; });
  if (it == ref.end()) return std::nullopt;
  if (it->t_s == t) return it->value;
  if (it == ref.begin()) return std::nullopt;
  const TimedValue& b = *it;
  const TimedValue& a = *(it - 1);
  if (b.t_s - a.t_s > max_gap_s) return std::nullopt;
  const double f = (t - a.t_s) / (b.t_s - a.t_s);
  return a.value + f * (b.value - a.value);
}

std::vector<ComparedPair> PairsAt(const std::vector<TimedValue>& sensor,
                                  const std::vector<TimedValue>& ref,
                                  double lag_s, double max_gap_s) {
  std::vector<ComparedPair> out;
  for (const TimedValue& s : sensor) {
    if (const auto r = ReferenceAt(ref, s.t_s - lag_s, max_gap_s)) {
      out.push_back({s.t_s, s.value, *r});
    }
  }
  return out;
}

// Pearson's r; nullopt when either side is constant.
std::optional<double> Correlation(const std::vector<ComparedPair>& p) {
  const double n = static_cast<double>(p.size());
  double ms = 0, mr = 0;
  for (const ComparedPair& q : p) {
    ms += q.sensor;
    mr += q.reference;
  }
  ms /= n;
  mr /= n;
  double ss = 0, rr = 0, sr = 0;
  for (const ComparedPair& q : p) {
    ss += (q.sensor - ms) * (q.sensor - ms);
    rr += (q.reference - mr) * (q.reference - mr);
    sr += (q.sensor - ms) * (q.reference - mr);
  }
  if (!(ss > 0) || !(rr > 0)) return std::nullopt;
  return sr / std::sqrt(ss * rr);
}

double Rmse(const std::vector<ComparedPair>& p) {
  if (p.empty()) return 0;
  double sum = 0;
  for (const ComparedPair& q : p) {
    sum += (q.sensor - q.reference) * (q.sensor - q.reference);
  }
  return std::sqrt(sum / static_cast<double>(p.size()));
}

// Every k-th sample, at most 'max' of them (all when max is 0).
std::vector<TimedValue> Thinned(const std::vector<TimedValue>& s, size_t max) {
  if (max == 0 || s.size() <= max) return s;
  const size_t k = (s.size() + max - 1) / max;
  std::vector<TimedValue> out;
  for (size_t i = 0; i < s.size(); i += k) out.push_back(s[i]);
  return out;
}

}  // namespace

Result<ReferenceComparison> CompareWithReference(
    const std::vector<TimedValue>& sensor,
    const std::vector<TimedValue>& reference,
    const ReferenceComparisonOptions& options) {
  if (auto st = CheckSeries(sensor, "sensor"); !st) {
    return Unexpected{st.error()};
  }
  if (auto st = CheckSeries(reference, "reference"); !st) {
    return Unexpected{st.error()};
  }
  if (!(options.max_lag_s >= 0) || !(options.lag_step_s > 0) ||
      !(options.max_gap_s > 0) || options.min_pairs < 3 ||
      options.max_lag_s / options.lag_step_s > 100'000) {
    return MakeError("bad_reference_data", "bad comparison options");
  }
  // Every lag step is tried (a noise-like signal correlates at its true lag
  // only, and a plume's peak is narrower than any coarse step), on a series
  // thinned so that lags x samples stays near 4 million pairings: an hour
  // either way is 7201 lags on some 550 samples.
  const double step = options.lag_step_s;
  const auto steps = static_cast<int64_t>(std::floor(options.max_lag_s / step));
  const double lags = 2 * static_cast<double>(steps) + 1;
  size_t samples = static_cast<size_t>(std::max(200.0, 4e6 / lags));
  if (options.max_search_samples > 0) {
    samples = std::min(samples, options.max_search_samples);
  }
  const std::vector<TimedValue> thin = Thinned(sensor, samples);
  std::optional<double> best_r;
  double best_lag = 0;
  for (int64_t i = -steps; i <= steps; ++i) {
    const double lag = static_cast<double>(i) * step;
    const auto pairs = PairsAt(thin, reference, lag, options.max_gap_s);
    if (pairs.size() < options.min_pairs) continue;
    const auto r = Correlation(pairs);
    // Ties go to the smaller lag.
    if (r && (!best_r || *r > *best_r + 1e-12 ||
              (std::abs(*r - *best_r) <= 1e-12 &&
               std::abs(lag) < std::abs(best_lag)))) {
      best_r = r;
      best_lag = lag;
    }
  }
  if (!best_r) {
    return MakeError("too_little_overlap",
                     "at no lag within " +
                         std::to_string(static_cast<int>(options.max_lag_s)) +
                         " s do " + std::to_string(options.min_pairs) +
                         " sensor samples meet varying reference readings");
  }
  ReferenceComparison out;
  out.lag_s = best_lag;
  out.correlation = *best_r;
  out.compared = PairsAt(sensor, reference, best_lag, options.max_gap_s);
  out.pairs = out.compared.size();
  // Reported over every sample, not the thinned ones the search used.
  if (const auto r = Correlation(out.compared)) out.correlation = *r;
  const double n = static_cast<double>(out.pairs);
  double mt = 0, md = 0;
  for (const ComparedPair& q : out.compared) {
    out.mean_sensor += q.sensor;
    out.mean_reference += q.reference;
    mt += q.t_s;
    md += q.sensor - q.reference;
  }
  out.mean_sensor /= n;
  out.mean_reference /= n;
  mt /= n;
  md /= n;
  out.bias = md;
  out.rmse = Rmse(out.compared);
  double stt = 0, std_ = 0;
  for (const ComparedPair& q : out.compared) {
    stt += (q.t_s - mt) * (q.t_s - mt);
    std_ += (q.t_s - mt) * (q.sensor - q.reference - md);
  }
  const double slope_per_s = stt > 0 ? std_ / stt : 0;
  out.drift_per_hour = slope_per_s * 3600;
  out.span_s = out.compared.back().t_s - out.compared.front().t_s;
  out.drift_over_span = slope_per_s * out.span_s;
  const auto zero = PairsAt(sensor, reference, 0, options.max_gap_s);
  out.pairs_at_zero_lag = zero.size();
  out.rmse_at_zero_lag = Rmse(zero);
  return out;
}

}  // namespace canary::mapping
