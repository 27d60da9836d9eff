// How a robot's gas sensor agrees with a reference instrument carried to
// the same places (the second paper validates its unit "in comparison with
// measurements obtained by commercial, standard sensors"): the lag between
// them, and at that lag the bias, RMSE, correlation and the drift of the
// difference over the mission. Times in seconds (any common epoch),
// values in one unit.
#ifndef CANARY_MAPPING_GAS_REFERENCE_COMPARISON_H_
#define CANARY_MAPPING_GAS_REFERENCE_COMPARISON_H_

#include <cstddef>
#include <vector>

#include "common/result.h"

namespace canary::mapping {

struct TimedValue {
  double t_s = 0;
  double value = 0;
};

struct ReferenceComparisonOptions {
  // Lags tried, both ways: the sensor may answer later (a slower cell, a
  // longer inlet) or earlier than the reference.
  double max_lag_s = 120;
  double lag_step_s = 1;
  // The reference is interpolated only between samples this close.
  double max_gap_s = 30;
  std::size_t min_pairs = 10;
  // The lag is searched on at most this many sensor samples (evenly
  // thinned; fewer for a wide search, see below; 0: no cap of its own);
  // the statistics use all of them.
  std::size_t max_search_samples = 5000;
};

struct ComparedPair {
  double t_s = 0;  // The sensor's sample time.
  double sensor = 0;
  double reference = 0;  // At t_s - lag_s.
};

struct ReferenceComparison {
  // The sensor reads what the reference read lag_s earlier (negative: it
  // leads). Chosen as the lag of highest correlation.
  double lag_s = 0;
  std::size_t pairs = 0;
  double bias = 0;  // Mean of sensor - reference.
  double rmse = 0;
  double correlation = 0;  // Pearson's r.
  // Least-squares slope of (sensor - reference) over time, per hour, and
  // what it adds up to over the compared span.
  double drift_per_hour = 0;
  double drift_over_span = 0;
  double span_s = 0;
  double rmse_at_zero_lag = 0;  // Without the lag correction (0 if none).
  std::size_t pairs_at_zero_lag = 0;
  double mean_reference = 0, mean_sensor = 0;
  std::vector<ComparedPair> compared;  // At lag_s, for plots.
};

// Both series sorted by time. Fails ("bad_reference_data") on unsorted or
// non-finite samples or bad options, and ("too_little_overlap") when no
// lag pairs min_pairs samples or the reference does not vary at any lag
// (no correlation to find). Cost: every lag step, on the sensor series
// thinned to max(200, 4e6 / lags) samples (and max_search_samples): some 4
// million pairings x log(reference samples), plus a pass over all samples.
Result<ReferenceComparison> CompareWithReference(
    const std::vector<TimedValue>& sensor,
    const std::vector<TimedValue>& reference,
    const ReferenceComparisonOptions& options = {});

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_REFERENCE_COMPARISON_H_
