// The station pipeline's per-message costs: decoding robot frames and putting
// scans into the grid. Run: build/bin/canary-pipeline-bench
// (figures and the command line are recorded in docs/BENCHMARKS.md).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "mapping/gas/kernel_dmv.h"
#include "mapping/grid/occupancy_grid.h"
#include "robot-link/protocol/codec.h"

namespace canary {
namespace {

mapping::LaserScan MineScan(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> range(2.0f, 15.0f);
  mapping::LaserScan scan;
  scan.angle_min_rad = -M_PI / 2;
  scan.angle_max_rad = M_PI / 2;
  scan.angle_increment_rad = M_PI / 180;
  scan.range_min_m = 0.1;
  scan.range_max_m = 30;
  for (int i = 0; i < 181; ++i) scan.ranges_m.push_back(range(rng));
  return scan;
}

void BM_InsertScan(benchmark::State& state) {
  mapping::OccupancyGridOptions options;
  options.resolution_m = static_cast<double>(state.range(0)) / 100.0;
  mapping::OccupancyGrid grid(options);
  const auto scan = MineScan(1);
  double x = 0;
  for (auto _ : state) {
    grid.InsertScan({x, 0, 0.1}, scan);
    x += 0.05;
    if (x > 20) x = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("181 beams, 2-15 m, " + std::to_string(state.range(0)) +
                 " cm cells");
}
BENCHMARK(BM_InsertScan)->Arg(5)->Arg(10);

void BM_DecodeLaserScan(benchmark::State& state) {
  robot_link::RobotMessage m{
      {0, "laser_scan", "ugv1", 7, FromUnixSeconds(1797052180.5)},
      robot_link::LaserScanMessage{"laser0", MineScan(2)}};
  const std::string text = robot_link::Encode(m);
  for (auto _ : state) {
    auto r = robot_link::Decode(text);
    benchmark::DoNotOptimize(r);
  }
  state.SetBytesProcessed(
      static_cast<int64_t>(state.iterations() * text.size()));
  state.SetLabel(std::to_string(text.size()) + " B frame");
}
BENCHMARK(BM_DecodeLaserScan);

void BM_DecodeGas(benchmark::State& state) {
  robot_link::RobotMessage m{
      {0, "gas", "ugv1", 7, FromUnixSeconds(1797052180.5)},
      robot_link::GasReading{"gas-H2S", "H2S", 12.5, "ppm", "electrochemical"}};
  const std::string text = robot_link::Encode(m);
  for (auto _ : state) {
    auto r = robot_link::Decode(text);
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeGas);

// One gas reading into a Kernel DM+V map: sigma = range(0) cm on 20 cm
// cells, the readings walking a 40 m line.
void BM_GasMapAdd(benchmark::State& state) {
  mapping::KernelDmvOptions options;
  options.kernel_width_m = static_cast<double>(state.range(0)) / 100.0;
  options.cell_size_m = 0.2;
  auto map = mapping::KernelDmvMap::Create(options);
  double x = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(map->Add({x, 0.3 * std::sin(x), 1.0 + x, 0}));
    x += 0.25;
    if (x > 40) x = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GasMapAdd)->Arg(50)->Arg(100)->Arg(200);

// Drawing mean, variance and confidence of a 50 x 50 m site (250 x 250
// cells of 20 cm, sigma 1 m) after range(0) readings along a lawnmower
// path: what a dashboard refresh costs.
void BM_GasMapRender(benchmark::State& state) {
  mapping::KernelDmvOptions options;
  options.kernel_width_m = 1.0;
  options.cell_size_m = 0.2;
  auto map = mapping::KernelDmvMap::Create(options);
  const int n = static_cast<int>(state.range(0));
  for (int i = 0; i < n; ++i) {
    const double along = std::fmod(i * 0.25, 50.0);
    const double lane = std::floor(i * 0.25 / 50.0) * 2.0;
    (void)map->Add({along, std::fmod(lane, 50.0), 1.0 + 0.01 * (i % 97), 0});
  }
  for (auto _ : state) {
    auto raster = map->Render(0, 0, 49.99, 49.99);
    benchmark::DoNotOptimize(raster);
  }
  state.SetLabel(std::to_string(n) + " readings");
}
BENCHMARK(BM_GasMapRender)->Arg(1000)->Arg(10000)->Arg(100000);

}  // namespace
}  // namespace canary

BENCHMARK_MAIN();
