// The station pipeline's per-message costs: decoding robot frames and putting
// scans into the grid. Run: build/bin/canary-pipeline-bench
// (figures and the command line are recorded in docs/BENCHMARKS.md).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "mapping/gas/kernel_dmv.h"
#include "mapping/grid/occupancy_grid.h"
#include "robot-link/protocol/codec.h"
#include "server/core/gas_sensors.h"
#include "storage/sensor_store.h"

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

// A gas reading that carries its cell's raw signal instead of a value.
robot_link::GasReading RawCo(double ua) {
  robot_link::GasReading g{"gas-CO", "CO", 0, "ppm", "electrochemical"};
  g.has_value = false;
  g.raw = robot_link::RawGasSignal{ua, "uA", 14.0, std::nullopt, 600.0};
  return g;
}

void BM_DecodeRawGas(benchmark::State& state) {
  robot_link::RobotMessage m{
      {0, "gas", "ugv1", 7, FromUnixSeconds(1797052180.5)}, RawCo(3.2)};
  const std::string text = robot_link::Encode(m);
  for (auto _ : state) {
    auto r = robot_link::Decode(text);
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeRawGas);

// The station's conversion of a raw signal: its calibration, the
// cross-sensitivity correction with the robot's H2S reading, the flags.
void BM_AcceptRawGas(benchmark::State& state) {
  storage::CalibrationRecord c;
  c.id = 1;
  c.robot = "ugv1";
  c.sensor_id = "gas-CO";
  c.gas = "CO";
  c.model.kind = mapping::CalibrationKind::kLinear;
  c.model.zero_signal = 0.05;
  c.model.sensitivity = 0.07;
  c.cross_sensitivity = {{"H2S", 0.25}};
  c.created = FromUnixSeconds(1797052000);
  storage::SensorEventRecord bump;
  bump.robot = "ugv1";
  bump.sensor_id = "gas-CO";
  bump.type = "bump";
  bump.passed = true;
  bump.time = FromUnixSeconds(1797052000);
  server::GasSensors sensors;
  sensors.SetRecords({c}, {bump}, {});
  robot_link::GasReading h2s{"gas-H2S", "H2S", 8, "ppm", "electrochemical"};
  double t = 1797052180;
  for (auto _ : state) {
    if (!sensors.Accept("ugv1", h2s, t)) state.SkipWithError("H2S refused");
    auto r = sensors.Accept("ugv1", RawCo(3.2), t);
    benchmark::DoNotOptimize(r);
    t += 0.5;
  }
  state.SetItemsProcessed(2 * state.iterations());
  state.SetLabel("an H2S value and a raw CO signal per iteration");
}
BENCHMARK(BM_AcceptRawGas);

// Readings to SQLite as the station flushes them: range(0) per
// transaction, on a real file (WAL, synchronous=FULL).
void BM_StoreReadings(benchmark::State& state) {
  const auto path =
      std::filesystem::temp_directory_path() /
      ("canary-bench-readings-" + std::to_string(::getpid()) + ".db");
  {
    auto store = storage::SensorStore::Open(path.string());
    if (!store) {
      state.SkipWithError(store.error().message.c_str());
      return;
    }
    std::vector<storage::GasReadingRecord> batch(
        static_cast<size_t>(state.range(0)));
    uint64_t seq = 0;
    for (auto _ : state) {
      for (auto& r : batch) {
        r.robot = "ugv1";
        r.boot_id = "b";
        r.seq = ++seq;
        r.sensor_id = "gas-CO";
        r.gas = "CO";
        r.value = 12.5;
        r.unit = "ppm";
        r.raw_value = 0.9;
        r.raw_unit = "uA";
        r.calibration_id = 1;
      }
      auto n = store->InsertReadings(batch);
      benchmark::DoNotOptimize(n);
    }
    state.SetItemsProcessed(state.iterations() * state.range(0));
  }
  for (const char* suffix : {"", "-wal", "-shm"}) {
    std::filesystem::remove(path.string() + suffix);
  }
}
BENCHMARK(BM_StoreReadings)->Arg(1)->Arg(20)->Arg(500)->UseRealTime();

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
