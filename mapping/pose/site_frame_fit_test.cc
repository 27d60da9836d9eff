#include "mapping/pose/site_frame_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

namespace canary::mapping {
namespace {

constexpr double kTrueYaw = 0.30;
constexpr double kTrueEast = 120.0, kTrueNorth = -45.0, kTrueUp = 10.0;

// An L-shaped track, 40 m east then 30 m north, one point per metre, with
// GPS error: per axis a Gauss-Markov process (σ 'sigma_m', correlated over
// 'correlation_m' of track), as real receivers wander.
std::vector<GpsCorrespondence> Track(double sigma_m, double correlation_m,
                                     unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0, 1);
  const double a = correlation_m > 0 ? std::exp(-1.0 / correlation_m) : 0;
  double ex = sigma_m * unit(rng), ey = sigma_m * unit(rng);
  std::vector<GpsCorrespondence> out;
  auto add = [&](double x, double y) {
    ex = a * ex + std::sqrt(1 - a * a) * sigma_m * unit(rng);
    ey = a * ey + std::sqrt(1 - a * a) * sigma_m * unit(rng);
    GpsCorrespondence p;
    p.x_m = x;
    p.y_m = y;
    p.z_m = 0.5;
    const double c = std::cos(kTrueYaw), s = std::sin(kTrueYaw);
    p.east_m = kTrueEast + c * x - s * y + ex;
    p.north_m = kTrueNorth + s * x + c * y + ey;
    p.up_m = kTrueUp + 0.5;
    p.horizontal_sigma_m = sigma_m > 0 ? sigma_m : 1.0;
    out.push_back(p);
  };
  for (int i = 0; i <= 40; ++i) add(i, 0);
  for (int i = 1; i <= 30; ++i) add(40, i);
  return out;
}

TEST(SiteFrameFitTest, ExactFixesGiveTheExactTransform) {
  const auto pairs = Track(0, 0, 1);
  auto fit = FitSiteFrame(pairs);
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_NEAR(fit->yaw_rad, kTrueYaw, 1e-12);
  EXPECT_NEAR(fit->east_m, kTrueEast, 1e-9);
  EXPECT_NEAR(fit->north_m, kTrueNorth, 1e-9);
  EXPECT_NEAR(fit->up_m, kTrueUp, 1e-9);
  EXPECT_LT(fit->rms_residual_m, 1e-9);
  EXPECT_EQ(fit->correspondences, 71);
  EXPECT_EQ(fit->downweighted, 0);
  double e, n;
  fit->SiteToEnu(10, 5, &e, &n);
  EXPECT_NEAR(e, kTrueEast + std::cos(kTrueYaw) * 10 - std::sin(kTrueYaw) * 5,
              1e-9);
  EXPECT_NEAR(n, kTrueNorth + std::sin(kTrueYaw) * 10 + std::cos(kTrueYaw) * 5,
              1e-9);
}

TEST(SiteFrameFitTest, HeadingsAllRoundTheCircle) {
  for (double yaw : {-3.0, -1.5, 0.0, 1.5, 3.1}) {
    std::vector<GpsCorrespondence> pairs;
    for (int i = 0; i < 30; ++i) {
      GpsCorrespondence p;
      p.x_m = 2.0 * i;
      p.y_m = (i % 5) * 3.0;
      p.east_m = std::cos(yaw) * p.x_m - std::sin(yaw) * p.y_m;
      p.north_m = std::sin(yaw) * p.x_m + std::cos(yaw) * p.y_m;
      pairs.push_back(p);
    }
    auto fit = FitSiteFrame(pairs);
    ASSERT_TRUE(fit);
    EXPECT_NEAR(fit->yaw_rad, yaw, 1e-12) << yaw;
  }
}

// The reported σ must be honest under correlated GPS error: the true
// heading lies within 2σ in most runs (a Gaussian would give 95 %).
TEST(SiteFrameFitTest, ReportedUncertaintyCoversTheTruth) {
  int yaw_covered = 0, origin_covered = 0;
  std::vector<double> yaw_errors_deg;
  constexpr int kRuns = 200;
  for (int seed = 0; seed < kRuns; ++seed) {
    const auto pairs = Track(2.0, 15.0, seed);
    auto fit = FitSiteFrame(pairs);
    ASSERT_TRUE(fit);
    const double yaw_error = std::abs(fit->yaw_rad - kTrueYaw);
    yaw_errors_deg.push_back(yaw_error * 180 / M_PI);
    if (yaw_error < 2 * fit->yaw_sigma_rad) ++yaw_covered;
    if (std::hypot(fit->east_m - kTrueEast, fit->north_m - kTrueNorth) <
        2.45 * fit->origin_sigma_m) {  // 2-D: 95 % at 2.45σ.
      ++origin_covered;
    }
  }
  EXPECT_GE(yaw_covered, kRuns * 85 / 100);
  EXPECT_GE(origin_covered, kRuns * 85 / 100);
  // A 2 m receiver over a 70 m track gets the heading to a few degrees
  // (measured: median 2.1°, 90th percentile 5.5°, worst 9.9°), which is why
  // the station waits for a longer track (a σ under 2°) before using a fit.
  std::sort(yaw_errors_deg.begin(), yaw_errors_deg.end());
  EXPECT_LT(yaw_errors_deg[kRuns / 2], 3.0);
  EXPECT_LT(yaw_errors_deg[kRuns * 9 / 10], 7.0);
}

// Two robots' tracks: the jump from one's last fix to the other's first is
// not track along which errors decorrelate.
TEST(SiteFrameFitTest, TracksOfTwoRobotsDoNotCountTheJumpBetweenThem) {
  auto pairs = Track(0.5, 0, 2);
  auto split = pairs;
  for (size_t i = split.size() / 2; i < split.size(); ++i) split[i].track = 1;
  // The second half far away, in both frames alike.
  for (auto* v : {&pairs, &split}) {
    for (size_t i = v->size() / 2; i < v->size(); ++i) {
      (*v)[i].x_m += 500;
      (*v)[i].east_m += 500 * std::cos(kTrueYaw);
      (*v)[i].north_m += 500 * std::sin(kTrueYaw);
    }
  }
  auto joined = FitSiteFrame(pairs);
  auto apart = FitSiteFrame(split);
  ASSERT_TRUE(joined && apart);
  EXPECT_NEAR(apart->yaw_rad, joined->yaw_rad, 1e-12);  // The same fit...
  // ...from fewer independent errors: an honestly larger sigma.
  EXPECT_GT(apart->yaw_sigma_rad, 1.5 * joined->yaw_sigma_rad);
}

TEST(SiteFrameFitTest, MultipathJumpsDoNotDragTheFit) {
  auto pairs = Track(0.5, 0, 7);
  for (size_t i = 0; i < pairs.size(); i += 8) {
    pairs[i].east_m += 40;  // A reflection off a headframe.
    pairs[i].north_m -= 25;
  }
  auto robust = FitSiteFrame(pairs);
  SiteFrameFitOptions plain;
  plain.huber_k = 1e9;
  auto least_squares = FitSiteFrame(pairs, plain);
  ASSERT_TRUE(robust);
  ASSERT_TRUE(least_squares);
  EXPECT_GT(robust->downweighted, 5);
  const double robust_error =
      std::hypot(robust->east_m - kTrueEast, robust->north_m - kTrueNorth);
  const double plain_error = std::hypot(least_squares->east_m - kTrueEast,
                                        least_squares->north_m - kTrueNorth);
  EXPECT_LT(robust_error, 1.5);
  EXPECT_GT(plain_error, 3 * robust_error);
  EXPECT_LT(std::abs(robust->yaw_rad - kTrueYaw), 0.02);
}

TEST(SiteFrameFitTest, RefusesWhatCannotFixTheHeading) {
  auto pairs = Track(0, 0, 1);
  auto few = FitSiteFrame(std::span(pairs).first(10));
  ASSERT_FALSE(few);
  EXPECT_EQ(few.error().code, "too_few_fixes");

  std::vector<GpsCorrespondence> spot(50);  // A robot parked at the portal.
  for (size_t i = 0; i < spot.size(); ++i) spot[i].x_m = 0.01 * i;
  auto parked = FitSiteFrame(spot);
  ASSERT_FALSE(parked);
  EXPECT_EQ(parked.error().code, "too_little_spread");

  pairs[3].north_m = std::nan("");
  auto bad = FitSiteFrame(pairs);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, "bad_input");
  pairs[3].north_m = 0;
  pairs[4].horizontal_sigma_m = 0;
  EXPECT_FALSE(FitSiteFrame(pairs));
}

TEST(SiteFrameCollectorTest, KeepsOnePerSpacingAndThinsEvenly) {
  SiteFrameCollectorOptions options;
  options.min_spacing_m = 1.0;
  options.max_kept = 10;
  SiteFrameCollector collector(options);
  GpsCorrespondence p;
  EXPECT_TRUE(collector.Add(p));
  p.x_m = 0.5;
  EXPECT_FALSE(collector.Add(p));  // Too close to the last kept one.
  p.x_m = std::nan("");
  EXPECT_FALSE(collector.Add(p));
  for (int i = 1; i <= 20; ++i) {
    p.x_m = i;
    EXPECT_TRUE(collector.Add(p));
  }
  const auto kept = std::as_const(collector).kept();
  EXPECT_LE(kept.size(), 10u);
  EXPECT_GE(kept.size(), 5u);
  // Evenly: no gap over twice the mean one.
  const double mean_gap = 20.0 / static_cast<double>(kept.size() - 1);
  for (size_t i = 1; i < kept.size(); ++i) {
    EXPECT_LE(kept[i].x_m - kept[i - 1].x_m, 2 * mean_gap + 1e-9) << i;
  }
  EXPECT_EQ(kept.front().x_m, 0);  // The start of the track is still there.
  EXPECT_EQ(kept.back().x_m, 20);  // And the newest.
  for (size_t i = 1; i < kept.size(); ++i)
    EXPECT_LT(kept[i - 1].x_m, kept[i].x_m);
  collector.Clear();
  EXPECT_TRUE(collector.kept().empty());
}

}  // namespace
}  // namespace canary::mapping
