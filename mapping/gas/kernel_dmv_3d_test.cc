#include "mapping/gas/kernel_dmv_3d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mapping/gas/kernel_dmv.h"

namespace canary::mapping {
namespace {

const double kInvSqrt2Pi = 1.0 / std::sqrt(2 * M_PI);

KernelDmv3dOptions UnitOptions() {
  KernelDmv3dOptions o;
  o.kernel_width_m = 1.0;
  o.cell_size_m = 1.0;
  o.cutoff_widths = 4.0;
  return o;
}

// Two readings three voxels apart on a 1 m grid, worked by hand from the
// model's formulas.
TEST(KernelDmv3dTest, TwoReadingsMatchTheFormulasByHand) {
  auto map = KernelDmv3dMap::Create(UnitOptions());
  ASSERT_TRUE(map);
  ASSERT_TRUE(map->Add({0.5, 0.5, 0.5, 1.0, 0}));  // Voxel (0, 0, 0).
  ASSERT_TRUE(map->Add({2.5, 0.5, 0.5, 3.0, 0}));  // Voxel (2, 0, 0).
  auto r = map->Render(0.1, 0.1, 0.1, 2.9, 0.9, 1.9);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->nx, 3);
  ASSERT_EQ(r->ny, 1);
  ASSERT_EQ(r->nz, 2);
  EXPECT_DOUBLE_EQ(r->background_mean, 2.0);
  const double sigma_omega = kInvSqrt2Pi;  // N(0, sigma): one reading's own.
  // Voxel (0, 0, 0): its own reading at d = 0 and the other at d = 2.
  const double w0 = kInvSqrt2Pi * (1 + std::exp(-2.0));
  const double r0 = kInvSqrt2Pi * (1 + 3 * std::exp(-2.0));
  const double a0 = 1 - std::exp(-(w0 / sigma_omega) * (w0 / sigma_omega));
  const double m0 = a0 * r0 / w0 + (1 - a0) * 2.0;
  const auto k0 = static_cast<std::size_t>(r->CellIndex(0.5, 0.5, 0.5));
  EXPECT_NEAR(r->weight[k0], w0, 1e-15);
  EXPECT_NEAR(r->confidence[k0], a0, 1e-15);
  EXPECT_NEAR(r->mean[k0], m0, 1e-14);
  // Voxel (1, 0, 0), halfway: equal weights, the mean is the average.
  const auto k1 = static_cast<std::size_t>(r->CellIndex(1.5, 0.5, 0.5));
  EXPECT_NEAR(r->weight[k1], 2 * kInvSqrt2Pi * std::exp(-0.5), 1e-15);
  EXPECT_NEAR(r->mean[k1], 2.0, 1e-14);
  // One voxel up from (0, 0, 0): d^2 = 1 and 5.
  const auto k_up = static_cast<std::size_t>(r->CellIndex(0.5, 0.5, 1.5));
  EXPECT_NEAR(r->weight[k_up], kInvSqrt2Pi * (std::exp(-0.5) + std::exp(-2.5)),
              1e-15);
  // Variance: the residuals are against each reading's own voxel mean,
  // m0 for the first and, by symmetry, 4 - m0 for the second.
  const double e1 = 1 - m0, e2 = 3 - (4 - m0);
  const double v0 = (e1 * e1 + e2 * e2) / 2;
  EXPECT_NEAR(r->background_variance, v0, 1e-14);
  const double spread0 = kInvSqrt2Pi * (e1 * e1 + std::exp(-2.0) * e2 * e2);
  EXPECT_NEAR(r->variance[k0], a0 * spread0 / w0 + (1 - a0) * v0, 1e-14);
  EXPECT_NEAR(map->MeanAt(0.7, 0.2, 0.9), m0, 1e-14);
}

// With every reading at one voxel-centre height and sigma_z = sigma, the
// layer through them is exactly the 2-D map (the kernel separates).
TEST(KernelDmv3dTest, AFlatLayerIsThe2dMap) {
  for (double beta : {0.0, 0.05}) {
    KernelDmvOptions o2;
    o2.kernel_width_m = 0.8;
    o2.cell_size_m = 0.25;
    o2.recency_decay_per_s = beta;
    KernelDmv3dOptions o3;
    o3.kernel_width_m = 0.8;
    o3.cell_size_m = 0.25;
    o3.recency_decay_per_s = beta;
    auto flat = KernelDmvMap::Create(o2);
    auto voxels = KernelDmv3dMap::Create(o3);
    ASSERT_TRUE(flat && voxels);
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> pos(0, 6), value(0, 50);
    const double z = 1.125;  // Centre of voxel layer 4.
    for (int i = 0; i < 300; ++i) {
      const double x = pos(rng), y = pos(rng), v = value(rng);
      ASSERT_TRUE(flat->Add({x, y, v, 10.0 * i}));
      ASSERT_TRUE(voxels->Add({x, y, z, v, 10.0 * i}));
    }
    auto r2 = flat->Render(0, 0, 6, 6);
    auto r3 = voxels->Render(0, 0, 0, 6, 6, 2);
    ASSERT_TRUE(r2 && r3);
    const GasMapRaster layer = r3->Layer(4);
    ASSERT_EQ(layer.width, r2->width);
    ASSERT_EQ(layer.height, r2->height);
    EXPECT_NEAR(r3->background_mean, r2->background_mean, 1e-9);
    EXPECT_NEAR(r3->background_variance, r2->background_variance, 1e-9);
    for (std::size_t k = 0; k < layer.mean.size(); ++k) {
      ASSERT_NEAR(layer.mean[k], r2->mean[k], 1e-9) << k << " beta " << beta;
      ASSERT_NEAR(layer.variance[k], r2->variance[k], 1e-7) << k;
      ASSERT_NEAR(layer.confidence[k], r2->confidence[k], 1e-12) << k;
    }
    EXPECT_TRUE(r3->Layer(9).mean.empty());  // Out of range.
  }
}

TEST(KernelDmv3dTest, TheVerticalKernelIsItsOwn) {
  KernelDmv3dOptions o = UnitOptions();
  o.vertical_kernel_width_m = 0.5;  // Gas in layers.
  auto map = KernelDmv3dMap::Create(o);
  ASSERT_TRUE(map);
  ASSERT_TRUE(map->Add({0.5, 0.5, 0.5, 5, 0}));
  auto r = map->Render(0, 0, 0, 1.9, 0.9, 1.9);
  ASSERT_TRUE(r);
  const double beside =
      r->weight[static_cast<std::size_t>(r->CellIndex(1.5, 0.5, 0.5))];
  const double above =
      r->weight[static_cast<std::size_t>(r->CellIndex(0.5, 0.5, 1.5))];
  EXPECT_NEAR(beside, kInvSqrt2Pi * std::exp(-0.5), 1e-15);
  EXPECT_NEAR(above, kInvSqrt2Pi * std::exp(-2.0), 1e-15);  // 1 m = 2 σ_z.
}

TEST(KernelDmv3dTest, RecentReadingsCountMoreWithTimeDecay) {
  KernelDmv3dOptions o = UnitOptions();
  o.recency_decay_per_s = 0.1;
  auto map = KernelDmv3dMap::Create(o);
  ASSERT_TRUE(map);
  ASSERT_TRUE(map->Add({0.5, 0.5, 0.5, 0.0, 0}));
  ASSERT_TRUE(map->Add({0.5, 0.5, 0.5, 10.0, 100}));
  // phi = e^-10 for the old one: the mean is the new value to 4e-4.
  EXPECT_NEAR(map->MeanAt(0.5, 0.5, 0.5), 10.0, 0.01);
  // Far beyond the stored exponent's range: still finite and right.
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(map->Add({0.5, 0.5, 0.5, 7.0, 200.0 + 100 * i}));
  }
  EXPECT_NEAR(map->MeanAt(0.5, 0.5, 0.5), 7.0, 1e-9);
}

TEST(KernelDmv3dTest, BadInputIsRefusedAndChangesNothing) {
  KernelDmv3dOptions bad = UnitOptions();
  bad.kernel_width_m = 0;
  EXPECT_FALSE(KernelDmv3dMap::Create(bad));
  bad = UnitOptions();
  bad.vertical_kernel_width_m = -1;
  EXPECT_FALSE(KernelDmv3dMap::Create(bad));
  bad = UnitOptions();
  bad.cell_size_m = 0.01;  // 800^3 voxels per reading.
  EXPECT_FALSE(KernelDmv3dMap::Create(bad));

  auto map = KernelDmv3dMap::Create(UnitOptions());
  ASSERT_TRUE(map);
  ASSERT_TRUE(map->Add({1, 1, 1, 2, 0}));
  auto nan = map->Add({1, std::nan(""), 1, 2, 0});
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().code, "bad_gas_reading");
  auto far = map->Add({1, 1, 2e5, 2, 0});
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().code, "position_outside_map");
  EXPECT_EQ(map->size(), 1u);
  EXPECT_NEAR(map->MeanAt(1, 1, 1), 2.0, 1e-12);
  EXPECT_FALSE(map->Render(0, 0, 0, -1, 1, 1));
  EXPECT_FALSE(map->Render(0, 0, 0, 1, 1, std::nan("")));
  auto huge = map->Render(-1000, -1000, -10, 1000, 1000, 10, 1'000'000);
  ASSERT_FALSE(huge);
  EXPECT_EQ(huge.error().code, "gas_map_window_too_large");
  auto empty = KernelDmv3dMap::Create(UnitOptions());
  EXPECT_FALSE(empty->RenderAll(1));
  EXPECT_FALSE(PredictiveNlpd3d(*empty, {{0, 0, 0, 1, 0}}));
}

// One reading 5 km off (a bad fix, but on the map's scale) must not make
// the whole map too large to draw: each group of readings gets its own box,
// drawn exactly as Render draws that box.
TEST(KernelDmv3dTest, RegionsDrawAFarOffReadingInItsOwnBox) {
  auto map = KernelDmv3dMap::Create(UnitOptions());
  ASSERT_TRUE(map);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(0, 10), z(0, 3);
  for (int i = 0; i < 300; ++i) {
    ASSERT_TRUE(map->Add({xy(rng), xy(rng), z(rng), 1 + xy(rng) / 10, 0}));
  }
  ASSERT_TRUE(map->Add({5000.5, 5000.5, 1.5, 7.0, 0}));
  auto all = map->RenderAll(1.0, 4'000'000);
  ASSERT_FALSE(all);
  EXPECT_EQ(all.error().code, "gas_map_window_too_large");

  auto regions = map->RenderRegions(1.0, 4'000'000);
  ASSERT_TRUE(regions);
  ASSERT_EQ(regions->rasters.size(), 2u);
  EXPECT_EQ(regions->skipped_regions, 0u);
  const GasVoxelRaster& site = regions->rasters[0];  // Most readings first.
  const GasVoxelRaster& lone = regions->rasters[1];
  EXPECT_LT(site.nx * site.ny * site.nz, 2000);
  EXPECT_LT(lone.nx * lone.ny * lone.nz, 50);
  EXPECT_GE(lone.CellIndex(5000.5, 5000.5, 1.5), 0);
  // The same numbers as Render over the same box.
  auto direct = map->Render(
      site.origin_x_m + 0.5, site.origin_y_m + 0.5, site.origin_z_m + 0.5,
      site.origin_x_m + site.nx - 0.5, site.origin_y_m + site.ny - 0.5,
      site.origin_z_m + site.nz - 0.5);
  ASSERT_TRUE(direct);
  ASSERT_EQ(direct->mean.size(), site.mean.size());
  EXPECT_DOUBLE_EQ(direct->background_variance, site.background_variance);
  for (size_t i = 0; i < site.mean.size(); ++i) {
    ASSERT_DOUBLE_EQ(direct->mean[i], site.mean[i]) << i;
    ASSERT_NEAR(direct->variance[i], site.variance[i], 1e-12) << i;
    ASSERT_DOUBLE_EQ(direct->confidence[i], site.confidence[i]) << i;
  }
  // A budget for the big group only: the lone reading is counted, not drawn.
  const size_t site_cells = site.mean.size();
  auto tight = map->RenderRegions(1.0, site_cells + 5);
  ASSERT_TRUE(tight);
  ASSERT_EQ(tight->rasters.size(), 1u);
  EXPECT_EQ(tight->skipped_regions, 1u);
  EXPECT_EQ(tight->skipped_readings, 1u);
  EXPECT_FALSE(map->RenderRegions(-1));
  auto empty = KernelDmv3dMap::Create(UnitOptions());
  EXPECT_FALSE(empty->RenderRegions(1));
}

// Methane rising from a floor feeder pools under a 4 m roof: readings on
// a UAV's lattice of heights find the source's column and its height.
std::vector<GasReading3d> RoofPool(unsigned seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(0, 12), z(0.3, 3.9);
  std::normal_distribution<double> noise(0, 0.02);
  std::vector<GasReading3d> out;
  for (int i = 0; i < n; ++i) {
    GasReading3d r{xy(rng), xy(rng), z(rng), 0, 0};
    const double d2 = (r.x_m - 8) * (r.x_m - 8) + (r.y_m - 4) * (r.y_m - 4);
    r.value = std::max(0.0, 0.05 +
                                2.0 * std::exp(-d2 / 4.0) *
                                    std::exp(-(3.5 - r.z_m) * (3.5 - r.z_m)) +
                                noise(rng));
    out.push_back(r);
  }
  return out;
}

TEST(KernelDmv3dTest, FindsTheSourceAndItsHeight) {
  KernelDmv3dOptions o;
  o.kernel_width_m = 0.8;
  o.vertical_kernel_width_m = 0.4;
  o.cell_size_m = 0.25;
  auto map = KernelDmv3dMap::Create(o);
  ASSERT_TRUE(map);
  const auto readings = RoofPool(1, 4000);
  for (const auto& r : readings) ASSERT_TRUE(map->Add(r));
  auto raster = map->RenderAll(0.5);
  ASSERT_TRUE(raster);
  HotSpotOptions h;
  h.min_value = 0.5;
  const auto spots = FindHotSpots3d(*raster, h, &readings);
  ASSERT_FALSE(spots.empty());
  EXPECT_LT(std::hypot(spots[0].x_m - 8, spots[0].y_m - 4), 0.6)
      << spots[0].x_m << ", " << spots[0].y_m;
  EXPECT_NEAR(spots[0].z_m, 3.5, 0.5);
  EXPECT_EQ(spots.size(), 1u);  // One source, not its noise.
  EXPECT_GT(spots[0].confidence, 0.5);
}

TEST(KernelDmv3dTest, NlpdPrefersAFittingKernelOnHeldOutReadings) {
  const auto train = RoofPool(2, 3000);
  const auto test = RoofPool(3, 500);
  auto nlpd = [&](double sigma) {
    KernelDmv3dOptions o;
    o.kernel_width_m = sigma;
    o.cell_size_m = 0.5;
    auto map = KernelDmv3dMap::Create(o);
    for (const auto& r : train) EXPECT_TRUE(map->Add(r));
    return PredictiveNlpd3d(*map, test).value_or(1e9);
  };
  const double fitting = nlpd(0.6), blurred = nlpd(3.0);
  EXPECT_LT(fitting, blurred - 0.5) << fitting << " vs " << blurred;
  EXPECT_TRUE(std::isfinite(fitting));
}

}  // namespace
}  // namespace canary::mapping
