// Frontiers for exploration (Yamauchi 1997): known-free cells next to
// unknown space, grouped into connected frontiers, each with a goal the
// robot may stand on near its middle. Frames: the site frame, metres.
#ifndef CANARY_MAPPING_PLANNING_FRONTIERS_H_
#define CANARY_MAPPING_PLANNING_FRONTIERS_H_

#include <optional>
#include <vector>

#include "mapping/planning/grid_planner.h"

namespace canary::mapping {

struct AreaBounds {
  double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;
  bool Contains(const Point2D& p) const {
    return p.x_m >= min_x_m && p.x_m <= max_x_m && p.y_m >= min_y_m &&
           p.y_m <= max_y_m;
  }
};

struct FrontierOptions {
  GridPlannerOptions grid;  // What the robot may stand on.
  // A frontier shorter than this is noise: a corner the laser grazed, a
  // cell it missed (the robot is 0.5 m wide; a door is wider).
  double min_length_m = 1.0;
  // The goal: the cell nearest the frontier's middle cell, within this,
  // where the robot may stand.
  double goal_search_m = 1.5;
  // Only frontier cells inside these, if given.
  std::optional<AreaBounds> bounds;
};

struct Frontier {
  Point2D middle;  // The frontier cell nearest its centroid.
  Point2D goal;
  double length_m = 0;  // Cells x resolution.
};

// The frontiers of 'raster' that have a goal, largest first. An unknown
// cell is one never observed, at least the robot's radius from every
// known obstacle (the shadows the laser leaves beside walls and in corners
// are no new space), or one outside the raster. Cost O(cells) plus a goal
// search per frontier.
std::vector<Frontier> FindFrontiers(const ClearanceRaster& raster,
                                    const FrontierOptions& options = {});

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_PLANNING_FRONTIERS_H_
