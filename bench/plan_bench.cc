// The ellipse-waypoint planner against grid A* (the optimum on the grid)
// on a map_server map (canary-slam's map.yaml, or the station's
// /api/maps/occupancy.yaml): random start and goal pairs where the robot
// may stand, each planned by both planners; planning time, length against the
// grid optimum, clearance, success where a grid path exists. Prints a
// table row (docs/BENCHMARKS.md) and writes plan_bench.json beside the map.
// Run: build/bin/canary-plan-bench MAP.yaml [PAIRS=300] [SEED=1]
// [RIDGE_SPACING_M=0.5, 0 for the ellipse waypoints alone]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "mapping/clustering/object_map.h"
#include "mapping/grid/map_export.h"
#include "mapping/planning/ellipse_planner.h"
#include "mapping/planning/grid_planner.h"

namespace {

using namespace canary::mapping;  // NOLINT(build/namespaces): a tool.
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(
        stderr,
        "usage: canary-plan-bench MAP.yaml [PAIRS] [SEED] [RIDGE_SPACING_M]\n");
    return 2;
  }
  const std::string yaml_path = argv[1];
  const int pairs = argc > 2 ? std::atoi(argv[2]) : 300;
  const unsigned seed =
      argc > 3 ? static_cast<unsigned>(std::atoi(argv[3])) : 1;
  std::ifstream yaml_in(yaml_path);
  auto yaml = ReadMapServerYaml(yaml_in);
  if (!yaml) {
    std::fprintf(stderr, "%s: %s\n", yaml_path.c_str(),
                 yaml.error().message.c_str());
    return 1;
  }
  const auto image_path =
      std::filesystem::path(yaml_path).parent_path() / yaml->image;
  std::ifstream pgm(image_path, std::ios::binary);
  auto image = ReadPgm(pgm);
  if (!image) {
    std::fprintf(stderr, "%s: %s\n", image_path.c_str(),
                 image.error().message.c_str());
    return 1;
  }
  const auto t0 = Clock::now();
  const ClearanceRaster raster = BuildClearance(*image, *yaml);
  const auto t1 = Clock::now();
  std::vector<Point2D> occupied;
  for (const auto& [x, y] : OccupiedPoints(*image, *yaml)) {
    occupied.push_back({x, y});
  }
  auto objects = FindObjects(occupied);
  if (!objects) {
    std::fprintf(stderr, "objects: %s\n", objects.error().message.c_str());
    return 1;
  }
  std::vector<ObjectShape> shapes;
  for (const auto& o : *objects) {
    shapes.insert(shapes.end(), o.parts.begin(), o.parts.end());
  }
  const auto t2 = Clock::now();
  EllipsePlannerOptions options;
  if (argc > 4) options.ridge_spacing_m = std::atof(argv[4]);  // 0: none.
  auto graph = BuildWaypointGraph(shapes, raster, options);
  if (!graph) return 1;
  const auto t3 = Clock::now();
  std::fprintf(stderr,
               "%lld x %lld cells; clearance %.0f ms; %zu objects, %zu shapes "
               "in %.0f ms; waypoint graph %zu nodes, %zu edges in %.0f ms\n",
               static_cast<long long>(raster.width),
               static_cast<long long>(raster.height), Ms(t1 - t0),
               objects->size(), shapes.size(), Ms(t2 - t1), graph->nodes.size(),
               graph->edges.size(), Ms(t3 - t2));

  // Start and goal cells where the robot may stand.
  const double need = options.grid.robot_radius_m + options.grid.margin_m;
  std::vector<int64_t> standable;
  for (int64_t k = 0; k < raster.width * raster.height; ++k) {
    if (raster.known_free[k] && raster.clearance_m[k] >= need) {
      standable.push_back(k);
    }
  }
  if (standable.empty()) {
    std::fprintf(stderr, "no cell where the robot may stand\n");
    return 1;
  }
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, standable.size() - 1);
  auto centre = [&](int64_t k) {
    return Point2D{(raster.ix0 + k % raster.width + 0.5) * raster.resolution_m,
                   (raster.iy0 + k / raster.width + 0.5) * raster.resolution_m};
  };
  std::vector<double> grid_ms, ellipse_ms, ratio;
  int grid_ok = 0, ellipse_ok = 0, both = 0, unsafe = 0;
  double worst_clearance = 1e9;
  for (int i = 0; i < pairs; ++i) {
    const Point2D a = centre(standable[pick(rng)]);
    const Point2D b = centre(standable[pick(rng)]);
    const auto g0 = Clock::now();
    auto on_grid = PlanOnGrid(raster, a, b, options.grid);
    const auto g1 = Clock::now();
    auto on_graph = PlanOnWaypointGraph(*graph, raster, a, b, options);
    const auto g2 = Clock::now();
    if (!on_grid) continue;  // No grid path: not a fair question.
    ++grid_ok;
    grid_ms.push_back(Ms(g1 - g0));
    ellipse_ms.push_back(Ms(g2 - g1));
    if (!on_graph) continue;
    ++ellipse_ok;
    ++both;
    ratio.push_back(on_graph->path.length_m /
                    std::max(on_grid->length_m, 1e-9));
    worst_clearance = std::min(worst_clearance, on_graph->path.min_clearance_m);
    if (on_graph->path.min_clearance_m < options.grid.robot_radius_m) ++unsafe;
  }
  const double success = grid_ok > 0 ? 100.0 * ellipse_ok / grid_ok : 0;
  std::printf(
      "| %s | %zu | %d | %.1f %% | %.2f / %.2f ms | %.2f / %.2f ms | %.3f / "
      "%.3f | %.2f m | %d |\n",
      std::filesystem::path(yaml_path).parent_path().filename().c_str(),
      graph->nodes.size(), grid_ok, success, Percentile(ellipse_ms, 0.5),
      Percentile(ellipse_ms, 0.95), Percentile(grid_ms, 0.5),
      Percentile(grid_ms, 0.95), Percentile(ratio, 0.5),
      Percentile(ratio, 0.95), worst_clearance, unsafe);
  std::ofstream json(std::filesystem::path(yaml_path).parent_path() /
                     "plan_bench.json");
  json << "{\"pairs\": " << pairs << ", \"grid_paths\": " << grid_ok
       << ", \"ellipse_paths\": " << ellipse_ok
       << ", \"median_ellipse_ms\": " << Percentile(ellipse_ms, 0.5)
       << ", \"median_grid_ms\": " << Percentile(grid_ms, 0.5)
       << ", \"median_length_ratio\": " << Percentile(ratio, 0.5)
       << ", \"p95_length_ratio\": " << Percentile(ratio, 0.95)
       << ", \"min_clearance_m\": " << worst_clearance
       << ", \"graph_build_ms\": " << Ms(t3 - t2) << "}\n";
  return 0;
}
