// The objects of a laser map, as the papers' planner wants them: the
// occupied cells split into equal rectangles, each rectangle's points
// clustered (K-means and EM, the clearer separation kept:
// point_clustering.h); an object is a set of points joined through
// neighbours within merge_distance_m (in one rectangle or across a
// border), with a shape fitted to it and to each cluster's share of it,
// its parts (ellipse_fit.h);
// and, between two versions of the map, the objects that moved or
// appeared (dynamic obstacles). An object is what hangs together through
// occupied cells; its parts are what the clustering saw in it (a pillar's
// four ribs, the two legs of an L), which hug it closer than one shape
// for the planner. Frames: the site frame, metres.
#ifndef CANARY_MAPPING_CLUSTERING_OBJECT_MAP_H_
#define CANARY_MAPPING_CLUSTERING_OBJECT_MAP_H_

#include <span>
#include <string>
#include <vector>

#include "common/result.h"
#include "mapping/clustering/ellipse_fit.h"
#include "mapping/clustering/point_clustering.h"
#include "mapping/grid/occupancy_grid.h"

namespace canary::mapping {

struct ObjectMapOptions {
  double rectangle_m = 10.0;  // Edge of the equal rectangles.
  // Points this close belong to one object: a gap narrower than the robot
  // is no passage, and a SLAM map's walls have holes of a few cells.
  double merge_distance_m = 0.5;
  // A rectangle with more points is thinned evenly to this many before
  // clustering (every point still belongs to its nearest cluster).
  int max_points_per_rectangle = 3000;
  ClusteringOptions clustering;
  ObjectShapeOptions shape;
};

struct MapObject {
  std::vector<Point2D> points;
  ObjectShape shape;
  std::vector<ObjectShape> parts;  // One per cluster in it.
};

// The centres of the grid's cells whose occupancy probability is above
// 'probability'. Cost O(allocated cells).
std::vector<Point2D> OccupiedCellCentres(const OccupancyGrid& grid,
                                         double probability = 0.65);

// The objects among 'occupied' (e.g. OccupiedCellCentres). Errors: bad
// options or points, "cancelled". Cost: the clustering of each rectangle
// (ClusterObjects) plus O(n) hashing for the merge.
Result<std::vector<MapObject>> FindObjects(std::span<const Point2D> occupied,
                                           const ObjectMapOptions& options = {},
                                           const CancelFn& cancel = {});

struct ObjectChange {
  enum class Kind { kStatic, kMoved, kNew };
  Kind kind = Kind::kStatic;
  int before = -1;     // The matching object of 'before', or -1 (new).
  double shift_m = 0;  // Of the shape's centre.
};

// Per object of 'after': the object of 'before' most of its points lie on
// (within match_distance_m), and whether it moved more than
// max_static_shift_m, or is new. Cost O(points) with a hash grid.
std::vector<ObjectChange> CompareObjects(const std::vector<MapObject>& before,
                                         const std::vector<MapObject>& after,
                                         double match_distance_m = 0.15,
                                         double max_static_shift_m = 0.3);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_CLUSTERING_OBJECT_MAP_H_
