// A* on the occupancy grid: the yardstick the ellipse planner is measured
// against (optimal on the grid), and the check that a path stays clear.
// The grid is turned into a clearance raster (exact Euclidean distance to
// the nearest occupied cell, Felzenszwalb & Huttenlocher 2012); a cell is
// passable when its clearance is at least the robot's radius plus a margin
// and it is known free (or unknown, if allowed). 8-connected moves, the
// octile distance as heuristic, so the path is the shortest on the grid.
// Frames: the site frame, metres.
#ifndef CANARY_MAPPING_PLANNING_GRID_PLANNER_H_
#define CANARY_MAPPING_PLANNING_GRID_PLANNER_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "common/result.h"
#include "mapping/grid/map_export.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/point_2d.h"

namespace canary::mapping {

struct GridPlannerOptions {
  // A raster larger than this is refused (empty): tiles scattered far
  // apart by a bad pose.
  int64_t max_raster_cells = int64_t{1} << 26;
  double robot_radius_m = 0.3;  // A P3-AT is about 0.5 m wide.
  double margin_m = 0.05;
  double occupied_probability = 0.65;
  double free_probability = 0.35;  // At most this is known free.
  bool unknown_is_passable = false;
  int64_t max_expansions = 4'000'000;
};

// Clearance per cell over a rectangle of the grid.
struct ClearanceRaster {
  int64_t ix0 = 0, iy0 = 0;  // Grid cell of (0, 0).
  int64_t width = 0, height = 0;
  double resolution_m = 0;
  std::vector<float> clearance_m;  // Row-major, row 0 the lowest y.
  std::vector<uint8_t> known_free;
  // Seen by a sensor at all (free, occupied or in between); the rest is
  // unexplored.
  std::vector<uint8_t> observed;

  int64_t Index(int64_t ix, int64_t iy) const {
    const int64_t c = ix - ix0, r = iy - iy0;
    if (c < 0 || r < 0 || c >= width || r >= height) return -1;
    return r * width + c;
  }
};

// The raster over the grid's allocated tiles. Cost O(cells).
ClearanceRaster BuildClearance(const OccupancyGrid& grid,
                               const GridPlannerOptions& options = {});
// The same from a map_server map (map_server's thresholds on the pixels;
// options' probabilities are not used). Cost O(pixels).
ClearanceRaster BuildClearance(const MapServerImage& image,
                               const MapServerYaml& yaml);

// Marks free (and observed) the cells between laser beams: an unobserved
// or undecided cell that is not occupied and has known-free cells on both
// sides along a row, a column or a diagonal, within max_gap_cells in all.
// Beams 1 degree apart leave 17 cm between them at 10 m, and an obstacle
// wider than that would have been hit; a robot that has scanned once from
// where it stands can then plan into what it saw. Occupied cells and the
// clearance stay as they are. Cost O(cells x max_gap_cells).
void FillBeamGaps(ClearanceRaster* raster, int max_gap_cells);

// The centre of the passable cell nearest 'p' within max_distance_m (p's
// own cell first), or nullopt. Cost O((max_distance / resolution)^2).
std::optional<Point2D> NearestPassable(const ClearanceRaster& raster, Point2D p,
                                       double max_distance_m,
                                       const GridPlannerOptions& options = {});

struct PlannedPath {
  std::vector<Point2D> points;  // Start, cell centres, goal.
  double length_m = 0;
  double min_clearance_m = 0;  // Of the cells it passes.
  int64_t expansions = 0;
};

// The shortest passable path from start to goal. Errors "start_blocked",
// "goal_blocked" (outside the map, too close to a wall, or not known free),
// "no_path", "cancelled" (asked at the first expansion and every 4096
// after), "too_long" (over max_expansions). Cost O(cells log cells) at
// worst.
Result<PlannedPath> PlanOnGrid(const ClearanceRaster& raster, Point2D start,
                               Point2D goal,
                               const GridPlannerOptions& options = {},
                               const std::function<bool()>& cancel = {});

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_PLANNING_GRID_PLANNER_H_
