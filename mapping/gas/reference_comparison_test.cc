#include "mapping/gas/reference_comparison.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace canary::mapping {
namespace {

// Plumes passing a reference detector over an hour.
double Plume(double t_s) {
  return 5 + 20 * std::exp(-std::pow((t_s - 900) / 120, 2)) +
         35 * std::exp(-std::pow((t_s - 2200) / 200, 2)) +
         3 * std::sin(t_s / 97);
}

// The robot's cell answers 8 s late, reads 2 ppm high and drifts up by
// 0.5 ppm an hour; the comparison finds all three.
TEST(ReferenceComparisonTest, FindsLagBiasAndDrift) {
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, 0.3);
  std::vector<TimedValue> reference, sensor;
  for (double t = 0; t <= 3600; t += 2) reference.push_back({t, Plume(t)});
  for (double t = 1; t <= 3600; t += 1) {
    sensor.push_back({t, Plume(t - 8) + 2 + 0.5 * t / 3600 + noise(rng)});
  }
  const auto c = CompareWithReference(sensor, reference);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NEAR(c->lag_s, 8, 1);
  EXPECT_NEAR(c->bias, 2.25, 0.1);  // 2 + the mean drift.
  EXPECT_NEAR(c->drift_per_hour, 0.5, 0.1);
  EXPECT_NEAR(c->drift_over_span, c->drift_per_hour * c->span_s / 3600, 1e-9);
  EXPECT_GT(c->correlation, 0.99);
  EXPECT_NEAR(c->rmse, std::hypot(2.25, 0.3), 0.15);
  EXPECT_GT(c->rmse_at_zero_lag, c->rmse);  // The lag costs agreement.
  EXPECT_GT(c->pairs, 3400u);
  EXPECT_EQ(c->compared.size(), c->pairs);
  EXPECT_NEAR(c->compared[100].reference,
              Plume(c->compared[100].t_s - c->lag_s), 0.05);
}

// A wide search (an hour either way) over a long log finds the same lag
// through its coarse-to-fine steps.
TEST(ReferenceComparisonTest, AWideSearchFindsTheLag) {
  std::vector<TimedValue> reference, sensor;
  for (double t = 0; t <= 4 * 3600; t += 2)
    reference.push_back({t, Plume(t / 4)});
  for (double t = 0; t <= 4 * 3600; t += 0.5) {
    sensor.push_back({t, Plume((t - 1234) / 4)});
  }
  ReferenceComparisonOptions wide;
  wide.max_lag_s = 3600;
  const auto c = CompareWithReference(sensor, reference, wide);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NEAR(c->lag_s, 1234, 1);
  EXPECT_GT(c->pairs, 20000u);  // The statistics use every sample.
  EXPECT_NEAR(c->bias, 0, 0.05);
}

TEST(ReferenceComparisonTest, RefusesWhatCannotBeCompared) {
  std::vector<TimedValue> reference, sensor;
  for (double t = 0; t < 100; t += 1) {
    reference.push_back({t, 3.0});  // Constant: nothing to correlate.
    sensor.push_back({t, std::sin(t)});
  }
  EXPECT_EQ(CompareWithReference(sensor, reference).error().code,
            "too_little_overlap");
  std::vector<TimedValue> later;  // An hour after the sensor's samples.
  for (double t = 3600; t < 3700; t += 1) later.push_back({t, std::sin(t)});
  EXPECT_EQ(CompareWithReference(sensor, later).error().code,
            "too_little_overlap");
  std::vector<TimedValue> unsorted = sensor;
  std::swap(unsorted[4], unsorted[5]);
  EXPECT_EQ(CompareWithReference(unsorted, later).error().code,
            "bad_reference_data");
  std::vector<TimedValue> nan = sensor;
  nan[3].value = std::nan("");
  EXPECT_EQ(CompareWithReference(nan, later).error().code,
            "bad_reference_data");
  ReferenceComparisonOptions bad;
  bad.lag_step_s = 0;
  EXPECT_EQ(CompareWithReference(sensor, later, bad).error().code,
            "bad_reference_data");
}

}  // namespace
}  // namespace canary::mapping
