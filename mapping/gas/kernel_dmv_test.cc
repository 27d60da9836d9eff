#include "mapping/gas/kernel_dmv.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace canary::mapping {
namespace {

KernelDmvOptions UnitOptions() {
  KernelDmvOptions o;
  o.kernel_width_m = 1.0;
  o.cell_size_m = 1.0;
  return o;
}

// A map of 'readings' with kernel width 'width_m' on 'cell_m' cells.
KernelDmvMap MapOf(const std::vector<GasReading>& readings, double width_m,
                   double cell_m, double decay_per_s = 0) {
  KernelDmvOptions o;
  o.kernel_width_m = width_m;
  o.cell_size_m = cell_m;
  o.recency_decay_per_s = decay_per_s;
  auto map = KernelDmvMap::Create(o);
  EXPECT_TRUE(map.has_value());
  for (const GasReading& r : readings) EXPECT_TRUE(map->Add(r).has_value());
  return std::move(*map);
}

GasMapRaster MustRender(const KernelDmvMap& map, double x0, double y0,
                        double x1, double y1) {
  auto raster = map.Render(x0, y0, x1, y1);
  EXPECT_TRUE(raster.has_value()) << raster.error().message;
  return raster.has_value() ? *raster : GasMapRaster{};
}

// Three readings on 1 m cells with sigma 1 m. The figures were worked out
// by hand from the paper's Eqs. 3-6 (N(0,1) = 0.398942 = sigma_Omega,
// N(1,1) = 0.241971, N(sqrt 2,1) = 0.146763, N(2,1) = 0.053991, ...).
TEST(KernelDmvTest, MatchesHandComputedValuesOnATinyGrid) {
  auto map = KernelDmvMap::Create(UnitOptions());
  ASSERT_TRUE(map.has_value());
  ASSERT_TRUE(map->Add({0.5, 0.5, 1.0}).has_value());
  ASSERT_TRUE(map->Add({2.5, 0.5, 3.0}).has_value());
  ASSERT_TRUE(map->Add({0.5, 1.5, 2.0}).has_value());
  EXPECT_DOUBLE_EQ(map->BackgroundMean(), 2.0);
  EXPECT_NEAR(map->confidence_scale(), 0.398942, 1e-6);

  const GasMapRaster r = MustRender(*map, 0, 0, 2.5, 1.5);
  ASSERT_EQ(r.width, 3);
  ASSERT_EQ(r.height, 2);
  struct Expected {
    int col, row;
    double weight, confidence, mean, variance;
  };
  for (const Expected& e :
       {Expected{0, 0, 0.694904, 0.951882, 1.527484, 0.204584},
        Expected{1, 0, 0.630704, 0.917864, 2.000000, 0.203459},
        Expected{1, 1, 0.535496, 0.834989, 2.000000, 0.173758}}) {
    const std::size_t k = static_cast<std::size_t>(e.row * r.width + e.col);
    SCOPED_TRACE("cell " + std::to_string(e.col) + "," + std::to_string(e.row));
    EXPECT_NEAR(r.weight[k], e.weight, 1e-6);
    EXPECT_NEAR(r.confidence[k], e.confidence, 1e-6);
    EXPECT_NEAR(r.mean[k], e.mean, 1e-6);
    EXPECT_NEAR(r.variance[k], e.variance, 1e-6);
  }
  // v0: the mean squared residual of the three readings against the mean
  // of their own cells (-0.527484, 0.451094, 0.292638).
  EXPECT_NEAR(r.background_variance, 0.189121, 1e-6);
}

TEST(KernelDmvTest, FarFromEveryReadingTheMapFallsBackToTheBackground) {
  auto map = KernelDmvMap::Create(UnitOptions());
  ASSERT_TRUE(map.has_value());
  ASSERT_TRUE(map->Add({0.5, 0.5, 1.0}).has_value());
  ASSERT_TRUE(map->Add({2.5, 0.5, 3.0}).has_value());
  const GasMapRaster r = MustRender(*map, 20, 20, 20, 20);
  ASSERT_EQ(r.mean.size(), 1u);
  EXPECT_EQ(r.weight[0], 0);
  EXPECT_EQ(r.confidence[0], 0);
  EXPECT_DOUBLE_EQ(r.mean[0], 2.0);
  EXPECT_DOUBLE_EQ(r.variance[0], r.background_variance);
  EXPECT_GT(r.background_variance, 0);
}

// A field with a peak at (12, 7): a plume-like bump on a background.
double Field(double x, double y) {
  const double dx = x - 12;
  const double dy = y - 7;
  return 400 + 300 * std::exp(-(dx * dx / 8 + dy * dy / 3));
}

// A lawnmower sweep over 24 x 14 m, lanes 1 m apart, a reading per 0.25 m,
// with noise of 5 ppm.
std::vector<GasReading> Sweep(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 5);
  std::vector<GasReading> out;
  double t = 0;
  for (int lane = 0; lane <= 14; ++lane) {
    for (int i = 0; i <= 96; ++i) {
      const double x = lane % 2 == 0 ? i * 0.25 : 24 - i * 0.25;
      const double y = lane;
      out.push_back({x, y, Field(x, y) + noise(rng), t});
      t += 1;
    }
  }
  return out;
}

TEST(KernelDmvTest, TheOrderOfReadingsDoesNotMatter) {
  std::vector<GasReading> readings = Sweep(1);
  KernelDmvOptions o;
  o.kernel_width_m = 0.8;
  o.cell_size_m = 0.2;
  auto forward = KernelDmvMap::Create(o);
  auto backward = KernelDmvMap::Create(o);
  ASSERT_TRUE(forward.has_value() && backward.has_value());
  for (const GasReading& r : readings) ASSERT_TRUE(forward->Add(r).has_value());
  for (auto it = readings.rbegin(); it != readings.rend(); ++it) {
    ASSERT_TRUE(backward->Add(*it).has_value());
  }
  const GasMapRaster a = MustRender(*forward, -1, -1, 25, 15);
  const GasMapRaster b = MustRender(*backward, -1, -1, 25, 15);
  ASSERT_EQ(a.mean.size(), b.mean.size());
  for (std::size_t k = 0; k < a.mean.size(); ++k) {
    ASSERT_NEAR(a.mean[k], b.mean[k], 1e-9) << k;
    ASSERT_NEAR(a.variance[k], b.variance[k], 1e-6) << k;
  }
}

// SLAM corrects where readings were: a map whose readings were moved is
// the map of the readings at their new places, with or without time decay
// (and across a rebase of the decay's stored scale).
TEST(KernelDmvTest, AMovedReadingIsAsIfAddedThere) {
  for (double beta : {0.0, 0.02, 5.0}) {
    SCOPED_TRACE(beta);
    std::vector<GasReading> readings = Sweep(1);
    KernelDmvOptions o;
    o.kernel_width_m = 0.8;
    o.cell_size_m = 0.2;
    o.recency_decay_per_s = beta;
    auto moved = KernelDmvMap::Create(o);
    auto placed = KernelDmvMap::Create(o);
    ASSERT_TRUE(moved && placed);
    for (const GasReading& r : readings) ASSERT_TRUE(moved->Add(r));
    // A loop closure shifts the first half of the track by (0.7, -0.4) m.
    for (std::size_t i = 0; i < readings.size() / 2; ++i) {
      ASSERT_TRUE(moved->Move(i, readings[i].x_m + 0.7, readings[i].y_m - 0.4));
      readings[i].x_m += 0.7;
      readings[i].y_m -= 0.4;
    }
    for (const GasReading& r : readings) ASSERT_TRUE(placed->Add(r));
    EXPECT_EQ(moved->readings()[0].x_m, readings[0].x_m);
    const GasMapRaster a = MustRender(*moved, -1, -1, 25, 15);
    const GasMapRaster b = MustRender(*placed, -1, -1, 25, 15);
    ASSERT_EQ(a.mean.size(), b.mean.size());
    for (std::size_t k = 0; k < a.mean.size(); ++k) {
      ASSERT_NEAR(a.mean[k], b.mean[k], 1e-9) << k;
      ASSERT_NEAR(a.confidence[k], b.confidence[k], 1e-9) << k;
      ASSERT_NEAR(a.variance[k], b.variance[k], 1e-6) << k;
    }
  }
  auto map = KernelDmvMap::Create({});
  ASSERT_TRUE(map->Add({1, 1, 5, 0}));
  EXPECT_FALSE(map->Move(1, 0, 0));             // No such reading.
  EXPECT_FALSE(map->Move(0, std::nan(""), 0));  // Nowhere.
  EXPECT_FALSE(map->Move(0, 1e9, 0));           // Off the map.
  EXPECT_EQ(map->readings()[0].x_m, 1);         // Unchanged.
}

// Two roadways side by side, a 0.5 m rib between them (y 2.0-2.5): a
// reading in one does not reach the other through the rock, but its
// weight goes round the end of the rib (x > 6), as gas would.
TEST(KernelDmvTest, WallsStopTheKernelButNotRoundACorner) {
  std::vector<std::pair<double, double>> rib;
  for (double x = -5; x < 6; x += 0.05) {
    for (double y = 2.0; y < 2.5; y += 0.05) rib.push_back({x, y});
  }
  KernelDmvOptions o;
  o.kernel_width_m = 1.0;
  o.cell_size_m = 0.25;
  auto open = KernelDmvMap::Create(o);
  o.barriers =
      std::make_shared<const GasBarriers>(GasBarriers::FromPoints(0.25, rib));
  auto walled = KernelDmvMap::Create(o);
  ASSERT_TRUE(open && walled);
  for (auto* m : {&*open, &*walled}) {
    ASSERT_TRUE(m->Add({0.1, 1.1, 50, 0}));  // South roadway, by the rib.
    ASSERT_TRUE(m->Add({5.6, 1.1, 50, 1}));  // Near the rib's end.
    ASSERT_TRUE(m->Add({-3, -3, 0, 2}));     // Far away, clean air.
  }
  const GasMapRaster a = MustRender(*open, -4, -4, 10, 6);
  const GasMapRaster b = MustRender(*walled, -4, -4, 10, 6);
  auto weight = [](const GasMapRaster& r, double x, double y) {
    return r.weight[static_cast<std::size_t>(r.CellIndex(x, y))];
  };
  // Across the rib from the first reading: reached without walls only.
  EXPECT_GT(weight(a, 0.1, 3.1), 0.05);
  EXPECT_EQ(weight(b, 0.1, 3.1), 0);
  // Its own side: the same weight either way.
  EXPECT_DOUBLE_EQ(weight(a, 0.1, 0.6), weight(b, 0.1, 0.6));
  // Round the rib's end (x 6.1, the north side): the second reading gets
  // there by the free cells past x = 6.
  EXPECT_GT(weight(b, 6.4, 2.9), 0);
  // The rib itself takes nothing.
  EXPECT_EQ(weight(b, 3.1, 2.1), 0);
  // The variance follows the same reach: no spread across the rib.
  EXPECT_DOUBLE_EQ(b.variance[static_cast<std::size_t>(b.CellIndex(0.1, 3.1))],
                   b.background_variance);
  // A move takes the walled kernel out as it went in.
  ASSERT_TRUE(walled->Move(0, 0.1, 4.0));  // Now in the north roadway.
  auto moved = KernelDmvMap::Create(o);
  ASSERT_TRUE(moved->Add({0.1, 4.0, 50, 0}));
  ASSERT_TRUE(moved->Add({5.6, 1.1, 50, 1}));
  ASSERT_TRUE(moved->Add({-3, -3, 0, 2}));
  const GasMapRaster c = MustRender(*walled, -4, -4, 10, 6);
  const GasMapRaster d = MustRender(*moved, -4, -4, 10, 6);
  for (std::size_t k = 0; k < c.weight.size(); ++k) {
    ASSERT_NEAR(c.weight[k], d.weight[k], 1e-12) << k;
  }
  // Barriers on other cells than the map's are refused.
  o.barriers =
      std::make_shared<const GasBarriers>(GasBarriers::FromPoints(0.1, rib));
  EXPECT_FALSE(KernelDmvMap::Create(o));
}

TEST(KernelDmvTest, AReadingChangesTheWeightsOfItsKernelOnly) {
  KernelDmvOptions o = UnitOptions();
  o.cutoff_widths = 2.0;
  auto map = KernelDmvMap::Create(o);
  ASSERT_TRUE(map.has_value());
  ASSERT_TRUE(map->Add({0.5, 0.5, 1.0}).has_value());
  const GasMapRaster before = MustRender(*map, -5, -5, 15, 5);
  ASSERT_TRUE(map->Add({10.5, 0.5, 7.0}).has_value());
  const GasMapRaster after = MustRender(*map, -5, -5, 15, 5);
  int changed = 0;
  for (int row = 0; row < after.height; ++row) {
    for (int col = 0; col < after.width; ++col) {
      const std::size_t k = static_cast<std::size_t>(row * after.width + col);
      const double dx = after.CellCentreX(col) - 10.5;
      const double dy = after.CellCentreY(row) - 0.5;
      if (std::hypot(dx, dy) <= 2.0) {
        EXPECT_GT(after.weight[k], before.weight[k]);
        ++changed;
      } else {
        EXPECT_EQ(after.weight[k], before.weight[k]);
      }
    }
  }
  EXPECT_EQ(changed, 13);  // Cell centres within 2 cells of a centre.
}

TEST(KernelDmvTest, OldReadingsFadeWithTheRecencyDecay) {
  KernelDmvOptions o = UnitOptions();
  o.recency_decay_per_s = 1.0;
  auto map = KernelDmvMap::Create(o);
  ASSERT_TRUE(map.has_value());
  // Far enough apart in time that the stored sums are rebased in between.
  for (double t : {0.0, 150.0, 300.0, 302.0}) {
    ASSERT_TRUE(map->Add({0.5, 0.5, t, t}).has_value());
  }
  const GasMapRaster r = MustRender(*map, 0, 0, 0, 0);
  const double n0 = 1.0 / std::sqrt(2 * 3.14159265358979323846);
  EXPECT_NEAR(r.weight[0] / n0, 1 + std::exp(-2.0), 1e-9);
  // The 0 s and 150 s readings weigh nothing now; the mean mixes the last
  // two by exp(-2).
  const double local = (302 + 300 * std::exp(-2.0)) / (1 + std::exp(-2.0));
  const double bg = local;  // The background weighs the same readings.
  const double alpha = r.confidence[0];
  EXPECT_NEAR(r.mean[0], alpha * local + (1 - alpha) * bg, 1e-6);
  EXPECT_NEAR(map->BackgroundMean(), bg, 1e-6);

  // Without the decay every reading counts the same.
  auto flat = KernelDmvMap::Create(UnitOptions());
  ASSERT_TRUE(flat.has_value());
  for (double t : {0.0, 150.0, 300.0, 302.0}) {
    ASSERT_TRUE(flat->Add({0.5, 0.5, t, t}).has_value());
  }
  EXPECT_NEAR(MustRender(*flat, 0, 0, 0, 0).weight[0] / n0, 4, 1e-9);
}

TEST(KernelDmvTest, BadReadingsAreRefusedAndChangeNothing) {
  auto map = KernelDmvMap::Create(UnitOptions());
  ASSERT_TRUE(map.has_value());
  ASSERT_TRUE(map->Add({0.5, 0.5, 1.0}).has_value());
  const double nan = std::nan("");
  const double inf = std::numeric_limits<double>::infinity();
  for (const GasReading& bad :
       {GasReading{nan, 0, 1}, GasReading{0, inf, 1}, GasReading{0, 0, nan},
        GasReading{0, 0, 1, nan}, GasReading{2e5, 0, 1}, GasReading{0, -2e5, 1},
        GasReading{0, 0, 1e300}}) {
    auto added = map->Add(bad);
    ASSERT_FALSE(added.has_value());
    EXPECT_FALSE(added.error().message.empty());
  }
  EXPECT_EQ(map->Add({2e5, 0, 1}).error().code, "position_outside_map");
  EXPECT_EQ(map->size(), 1u);
  EXPECT_DOUBLE_EQ(map->BackgroundMean(), 1.0);
  const GasMapRaster r = MustRender(*map, 0, 0, 0, 0);
  EXPECT_NEAR(r.weight[0], 0.398942, 1e-6);
}

TEST(KernelDmvTest, BadOptionsAndWindowsAreRefused) {
  for (auto change : std::vector<void (*)(KernelDmvOptions&)>{
           [](KernelDmvOptions& o) { o.kernel_width_m = 0; },
           [](KernelDmvOptions& o) { o.cell_size_m = -1; },
           [](KernelDmvOptions& o) { o.cutoff_widths = std::nan(""); },
           [](KernelDmvOptions& o) { o.confidence_scale = -1; },
           [](KernelDmvOptions& o) { o.recency_decay_per_s = -0.1; },
           [](KernelDmvOptions& o) {  // A million cells per reading.
             o.kernel_width_m = 10;
             o.cell_size_m = 0.01;
           }}) {
    KernelDmvOptions o;
    change(o);
    EXPECT_FALSE(KernelDmvMap::Create(o).has_value());
  }
  auto map = KernelDmvMap::Create(UnitOptions());
  ASSERT_TRUE(map.has_value());
  EXPECT_FALSE(map->RenderAll(1).has_value());  // Empty.
  ASSERT_TRUE(map->Add({0, 0, 1}).has_value());
  EXPECT_FALSE(map->Render(1, 0, 0, 1).has_value());  // Inverted.
  EXPECT_EQ(map->Render(0, 0, 1e4, 1e4, 1000).error().code,
            "gas_map_window_too_large");
}

TEST(KernelDmvTest, TheHotSpotsOfASweptPlumeAreAtItsPeak) {
  auto raster = MapOf(Sweep(2), 0.8, 0.1).RenderAll(1.0);
  ASSERT_TRUE(raster.has_value());
  const auto mean_peaks =
      FindHotSpots(*raster, {.field = GasField::kMean, .max_count = 3});
  ASSERT_FALSE(mean_peaks.empty());
  EXPECT_NEAR(mean_peaks[0].x_m, 12, 0.5);
  EXPECT_NEAR(mean_peaks[0].y_m, 7, 0.5);
  // The map is the field smoothed by the kernel: a peak of 300 over the
  // background with standard deviations 2 and 1.22 m, seen through a 0.8 m
  // kernel, keeps 300 sqrt(4 / 4.64) sqrt(1.5 / 2.14) = 233 of it.
  EXPECT_NEAR(mean_peaks[0].value, 633, 15);
  // Peaks come highest first and apart.
  for (std::size_t i = 1; i < mean_peaks.size(); ++i) {
    EXPECT_LE(mean_peaks[i].value, mean_peaks[i - 1].value);
    EXPECT_GE(std::hypot(mean_peaks[i].x_m - mean_peaks[0].x_m,
                         mean_peaks[i].y_m - mean_peaks[0].y_m),
              3.0);
  }
  // The variance is highest on the plume's flanks, where the field changes
  // most within a kernel: within a few metres of the source.
  const auto variance_peaks =
      FindHotSpots(*raster, {.field = GasField::kVariance, .max_count = 1});
  ASSERT_EQ(variance_peaks.size(), 1u);
  EXPECT_LT(std::hypot(variance_peaks[0].x_m - 12, variance_peaks[0].y_m - 7),
            4.0);
}

// NLPD of one Gaussian (the training set's mean and variance) for every
// place: a model that knows nothing of where the gas is.
double ConstantModelNlpd(const std::vector<GasReading>& train,
                         const std::vector<GasReading>& test) {
  double mean = 0;
  for (const GasReading& r : train) mean += r.value;
  mean /= static_cast<double>(train.size());
  double var = 0;
  for (const GasReading& r : train) var += (r.value - mean) * (r.value - mean);
  var /= static_cast<double>(train.size());
  double sum = 0;
  for (const GasReading& r : test) {
    sum += std::log(var) + (r.value - mean) * (r.value - mean) / var;
  }
  return sum / (2.0 * static_cast<double>(test.size())) +
         0.5 * std::log(2 * 3.14159265358979323846);
}

TEST(KernelDmvTest, AMapPredictsHeldOutReadingsBetterThanTheirMean) {
  const std::vector<GasReading> readings = Sweep(3);
  std::vector<GasReading> train, test;
  for (std::size_t i = 0; i < readings.size(); ++i) {
    (i % 2 == 0 ? train : test).push_back(readings[i]);
  }
  const KernelDmvMap map = MapOf(train, 0.8, 0.2);
  auto nlpd = PredictiveNlpd(map, test);
  ASSERT_TRUE(nlpd.has_value());

  const double flat = ConstantModelNlpd(train, test);
  EXPECT_LT(*nlpd, flat - 1.0);
  // The noise is 5 ppm, so no prediction can beat a Gaussian of that
  // width by much: NLPD >= log(5) + 1/2 log(2 pi e) = 3.03, less its spread.
  EXPECT_GT(*nlpd, 2.5);
}

TEST(KernelDmvTest, CrossValidationPrefersAWidthBetweenTheExtremes) {
  const std::vector<GasReading> readings = Sweep(4);
  // Folds of whole lanes, so a test reading's neighbours along the lane are
  // not in the training set.
  std::vector<int> fold_of;
  for (std::size_t i = 0; i < readings.size(); ++i) {
    fold_of.push_back(static_cast<int>(readings[i].y_m) % 5);
  }
  const std::vector<std::pair<double, double>> candidates = {
      {0.2, 0.4}, {0.8, 0.4}, {1.5, 0.4}, {6.0, 0.4}};
  int calls = 0;
  auto scores = CrossValidate(readings, fold_of, 5, false, KernelDmvOptions{},
                              candidates, {}, [&](int done, int total) {
                                ++calls;
                                EXPECT_LE(done, total);
                              });
  ASSERT_TRUE(scores.has_value()) << scores.error().message;
  ASSERT_EQ(scores->size(), 4u);
  EXPECT_EQ(calls, 20);
  std::size_t best = 0;
  for (std::size_t i = 0; i < scores->size(); ++i) {
    if ((*scores)[i].mean_nlpd < (*scores)[best].mean_nlpd) best = i;
    EXPECT_GE((*scores)[i].worst_nlpd, (*scores)[i].mean_nlpd);
  }
  EXPECT_NE(best, 0u);
  EXPECT_NE(best, 3u);

  // A cancel stops it with an error; mismatched folds are refused.
  EXPECT_FALSE(CrossValidate(readings, fold_of, 5, false, KernelDmvOptions{},
                             candidates, [] { return true; })
                   .has_value());
  fold_of.pop_back();
  EXPECT_FALSE(
      CrossValidate(readings, fold_of, 5, false, KernelDmvOptions{}, candidates)
          .has_value());
}

// The real CO2 readings of a Spot robot in the DARPA SubT Urban course
// (../shared/datasets/gas/spot2_urban_beta2_co2, 1030 readings, no times).
TEST(KernelDmvTest, OnSpotsCo2ReadingsTheMapPredictsAndFindsTheSource) {
  std::ifstream in(std::string(CANARY_TEST_SOURCE_DIR) +
                   "/../shared/datasets/gas/spot2_urban_beta2_co2/"
                   "gas_data_spot2_urban_beta2.txt");
  if (!in) GTEST_SKIP() << "../shared/datasets is not next to the checkout";
  std::vector<GasReading> readings;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    GasReading r;
    ASSERT_TRUE(fields >> r.x_m >> r.y_m >> r.value) << line;
    readings.push_back(r);
  }
  ASSERT_EQ(readings.size(), 1030u);
  const std::vector<GasReading> normalised =
      Normalised(readings, RangeOf(readings));

  // Held out: the last 20 % of the mission, predicted from the first 80 %
  // at the width cross-validation picks here (8 m; canary-gasmap, see
  // docs/BENCHMARKS.md). The map must beat the constant model clearly
  // (measured -1.10 against -0.82).
  const std::size_t cut = normalised.size() * 8 / 10;
  const std::vector<GasReading> train(normalised.begin(),
                                      normalised.begin() + cut);
  const std::vector<GasReading> test(normalised.begin() + cut,
                                     normalised.end());
  const KernelDmvMap map = MapOf(train, 8.0, 0.5);
  auto nlpd = PredictiveNlpd(map, test);
  ASSERT_TRUE(nlpd.has_value());
  EXPECT_LT(*nlpd, ConstantModelNlpd(train, test) - 0.2);

  // The suspected source, from a 1 m map of every reading cut to 1 m
  // around the readings: the variance map's highest peak is 5.3 m from gas
  // artifact 67 at (31.919, -4.233), and one of the mean map's three is
  // too. Not nearer: the CO2 sensor lags, so the high readings came as the
  // robot left the artifact, after 120 low ones beside it.
  const KernelDmvMap full = MapOf(readings, 1.0, 0.2);
  auto raster = full.RenderAll(2.0);
  ASSERT_TRUE(raster.has_value());
  auto distance = [](const GasHotSpot& p) {
    return std::hypot(p.x_m - 31.919, p.y_m - (-4.233));
  };
  const auto peaks = FindHotSpots(
      *raster, {.field = GasField::kVariance, .max_count = 1}, &readings);
  ASSERT_EQ(peaks.size(), 1u);
  EXPECT_LT(distance(peaks[0]), 6.0);
  const auto mean_peaks = FindHotSpots(
      *raster, {.field = GasField::kMean, .max_count = 3}, &readings);
  ASSERT_EQ(mean_peaks.size(), 3u);
  EXPECT_LT(std::min({distance(mean_peaks[0]), distance(mean_peaks[1]),
                      distance(mean_peaks[2])}),
            6.0);
}

// Two sources: a second one half as strong is a suspected source too; a
// bump a sixth as high (its excess over the background a sixteenth of the
// first's), like the noise around a source, is not.
TEST(KernelDmvTest, ALowBumpIsNotASecondSource) {
  auto map_with = [](double second_excess) {
    KernelDmvOptions o;
    o.kernel_width_m = 0.5;
    o.cell_size_m = 0.25;
    auto map = KernelDmvMap::Create(o);
    EXPECT_TRUE(map.has_value());
    for (int i = 0; i <= 80; ++i) {
      for (int j = 0; j <= 20; ++j) {
        const double x = i * 0.25;
        const double y = j * 0.25;
        const double a = std::hypot(x - 4, y - 2.5);
        const double b = std::hypot(x - 16, y - 2.5);
        EXPECT_TRUE(map->Add({x, y,
                              10 + 100 * std::exp(-a * a / 2) +
                                  second_excess * std::exp(-b * b / 2)})
                        .has_value());
      }
    }
    return map->RenderAll(0).value();
  };
  const auto strong = FindHotSpots(map_with(50), {.max_count = 5});
  ASSERT_EQ(strong.size(), 2u);
  EXPECT_NEAR(strong[0].x_m, 4, 0.3);
  EXPECT_NEAR(strong[1].x_m, 16, 0.3);
  const auto weak = FindHotSpots(map_with(15), {.max_count = 5});
  ASSERT_EQ(weak.size(), 1u);
  EXPECT_NEAR(weak[0].x_m, 4, 0.3);
  // An absolute floor: a strong source's peak, about 80 ppm, is under 100.
  EXPECT_TRUE(
      FindHotSpots(map_with(50), {.max_count = 5, .min_value = 100}).empty());
  // With the rule off, the weak bump is reported as well.
  const auto all =
      FindHotSpots(map_with(15), {.max_count = 5, .min_relative_excess = 0});
  EXPECT_EQ(all.size(), 2u);
}

// Wide kernels put maxima off the track, where no reading was taken; the
// support rule passes over them.
TEST(KernelDmvTest, PeaksFarFromEveryReadingAreNotSuspectedSources) {
  KernelDmvOptions o;
  o.kernel_width_m = 3.0;
  o.cell_size_m = 0.25;
  auto map = KernelDmvMap::Create(o);
  ASSERT_TRUE(map.has_value());
  // A straight track along y = 0 whose values rise towards its end at
  // x = 10: the weighted mean keeps rising past the end, off the track.
  std::vector<GasReading> track;
  for (int i = 0; i <= 40; ++i) {
    track.push_back({i * 0.25, 0, 400.0 + 10 * i});
    ASSERT_TRUE(map->Add(track.back()).has_value());
  }
  auto raster = map->RenderAll(6.0);
  ASSERT_TRUE(raster.has_value());
  const auto free = FindHotSpots(*raster, {.max_count = 1});
  ASSERT_EQ(free.size(), 1u);
  EXPECT_GT(free[0].x_m, 11.0);
  const auto supported = FindHotSpots(*raster, {.max_count = 1}, &track);
  ASSERT_EQ(supported.size(), 1u);
  EXPECT_LE(supported[0].x_m, 11.0);
  EXPECT_GT(supported[0].x_m, 8.0);
}

}  // namespace
}  // namespace canary::mapping
