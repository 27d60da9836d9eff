// Finds where a scan fits an occupancy map within a wide window around a
// guess (metres and tens of degrees off, where ICP and the hill climb only
// see their own basin): the branch-and-bound correlative scan matcher of
// Olson 2009 as Cartographer runs it (Hess et al. 2016). Every pose of a
// grid over x, y and yaw in the window is scored by the mean occupancy
// near the cells the scan's end points land in; coarse levels score whole
// blocks of poses by an upper bound (the maximum over the block), so most
// of the window is never scored pose by pose. The result is the best pose
// on that grid, exact in the sense that no other grid pose scores more.
// For relocalising a robot whose odometry restarted and for loop closures
// a filter's particles cannot reach.
#ifndef CANARY_MAPPING_SCAN_MATCHING_CORRELATIVE_MATCHER_2D_H_
#define CANARY_MAPPING_SCAN_MATCHING_CORRELATIVE_MATCHER_2D_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/point_2d.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct CorrelativeMatcherOptions {
  // The window: the guess ± linear_window_m in x and y, ± angular_window_rad
  // in yaw (map frame).
  double linear_window_m = 5.0;
  double angular_window_rad = 0.5;
  // Points beyond this range are not used; it also sets the yaw step (one
  // cell of arc at this range).
  double max_range_m = 20.0;
  // Branch-and-bound levels: the coarsest scores blocks of 2^depth x
  // 2^depth cells of offsets at once.
  int depth = 6;
  // A match must score more than this: the mean occupancy probability at
  // the points, each taken as the largest within one cell of it (unknown
  // cells count 0).
  double min_score = 0.5;
  // At most this many points are scored (evenly thinned).
  int max_points = 180;
  // Ambiguity: with ambiguity_radius_m > 0 the search also looks for the
  // best pose at least that far (in x and y, any yaw) from the best one
  // that scores above ambiguity_fraction of its score: a corridor, or a
  // place with a twin in the window, has one. Costs a second search,
  // pruned by that high bar.
  double ambiguity_radius_m = 0;
  double ambiguity_fraction = 0.9;
};

struct CorrelativeMatch {
  Pose2D pose_in_map;  // Of the sensor; on the search grid.
  double score = 0;    // Mean occupancy probability at the points.
  int64_t scored = 0;  // Candidates scored, all levels (the cost).
  // The best pose lies within a cell (or a yaw step) of the window's edge:
  // the score may go on rising beyond it, so it can be a slope the window
  // cut off (a scan reaching past the map's known part) rather than a peak.
  bool on_window_edge = false;
  // With ambiguity_radius_m > 0: the best pose that far from pose_in_map
  // scoring above ambiguity_fraction x score, if any.
  std::optional<Pose2D> runner_up_in_map;
  double runner_up_score = 0;  // 0 without one.
};

// The best grid pose for 'points_in_sensor' (sensor frame) in 'map' within
// the window around 'guess_in_map'. nullopt when no pose scores above
// min_score, when there are no usable points, or when 'cancel' returns true
// (it is asked between top-level candidates). Cost: building the window's
// bound grids, O(depth x ((2 window + 2 range) / resolution)^2) bytes and
// time, plus the candidates scored x points.
std::optional<CorrelativeMatch> MatchCorrelative(
    const OccupancyGrid& map, const std::vector<Point2D>& points_in_sensor,
    const Pose2D& guess_in_map, const CorrelativeMatcherOptions& options,
    const std::function<bool()>& cancel = {});

// The same search with the bound grids built once for the whole map, for
// matching many scans against one map (loop closures against a submap):
// each match then costs only its candidates. The grids take about
// (depth + 1) x the map's cells in bytes.
class CorrelativeMatcher2D {
 public:
  // 'map' is copied (its tiles are shared, copy on write). Cost: O(depth x
  // cells of the map's bounding box); nothing for a map without cells or
  // one over 8,000 x 8,000 cells (it then matches nothing).
  CorrelativeMatcher2D(const OccupancyGrid& map, int depth);

  // As MatchCorrelative, with options.depth taken as the constructor's.
  std::optional<CorrelativeMatch> Match(
      const std::vector<Point2D>& points_in_sensor, const Pose2D& guess_in_map,
      CorrelativeMatcherOptions options,
      const std::function<bool()>& cancel = {}) const;

  std::size_t bytes() const;

 private:
  struct Grids;
  OccupancyGrid map_;
  int depth_;
  std::shared_ptr<const Grids> grids_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SCAN_MATCHING_CORRELATIVE_MATCHER_2D_H_
