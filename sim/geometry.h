// 2-D geometry for the simulated world: points, wall segments, polygons,
// ray casting and clearance. Everything is in the site frame: x east (or
// along the site axis), y north, metres; angles in radians counter-clockwise
// from +x. Pure functions, no state.
#ifndef CANARY_SIM_GEOMETRY_H_
#define CANARY_SIM_GEOMETRY_H_

#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

namespace canary::sim {

// A point in the site frame, metres.
struct Point2 {
  double x_m = 0;
  double y_m = 0;
};

// A straight piece of wall from a to b (site frame, metres). Rays hit it from
// either side.
struct Segment {
  Point2 a;
  Point2 b;
};

// A closed, simple (not self-intersecting) polygon: the edge from the last
// vertex back to the first is implied. Either orientation.
using Polygon = std::vector<Point2>;
// An open chain of wall segments: vertex i to vertex i + 1, not closed.
using Polyline = std::vector<Point2>;

// An axis-aligned rectangle in the site frame, metres; edges included.
struct Rect {
  double min_x_m = 0;
  double min_y_m = 0;
  double max_x_m = 0;
  double max_y_m = 0;

  bool Contains(Point2 p) const {
    return p.x_m >= min_x_m && p.x_m <= max_x_m && p.y_m >= min_y_m &&
           p.y_m <= max_y_m;
  }
};

inline constexpr double kNoHit = std::numeric_limits<double>::infinity();

// The nearest intersection of a ray with a set of segments.
struct RayHit {
  double range_m = kNoHit;  // Distance from the origin; kNoHit if none.
  // Index into the segment list of the segment hit; meaningless if !hit().
  std::size_t segment = 0;
  // |cos| of the angle between the ray and the hit segment's normal:
  // 1 = head-on, 0 = grazing.
  double cos_incidence = 0;

  bool hit() const { return range_m != kNoHit; }
};

// Appends the edges of `polygon` (including the closing edge) to `out`.
void AppendPolygonEdges(const Polygon& polygon, std::vector<Segment>* out);
// Appends the segments of `polyline` (not closed) to `out`.
void AppendPolylineSegments(const Polyline& polyline,
                            std::vector<Segment>* out);

// Casts a ray from `origin` towards `angle_rad` (site frame) and returns the
// nearest hit at range (0, max_range_m]. A ray parallel to and on a segment
// does not hit it; a ray through a segment's end point does.
RayHit CastRay(std::span<const Segment> segments, Point2 origin,
               double angle_rad, double max_range_m = kNoHit);

// Even-odd rule. Points exactly on an edge may count either way.
bool PointInPolygon(const Polygon& polygon, Point2 p);

// Euclidean distance from `p` to the closest point of `segment`, metres.
double DistanceToSegment(Point2 p, const Segment& segment);

// Distance from `p` to the nearest segment, metres; kNoHit if there are none.
double DistanceToNearestWall(std::span<const Segment> segments, Point2 p);

// True if the closed segments `a` and `b` share a point (touching, crossing
// or overlapping).
bool SegmentsIntersect(const Segment& a, const Segment& b);

// Shortest distance between any point of `a` and any point of `b`, metres:
// 0 if they intersect. Degenerate segments (a == b) act as points.
double SegmentDistance(const Segment& a, const Segment& b);

// Shortest distance from any point of `path` to the nearest of `segments`,
// metres: how close a robot driving straight along `path` comes to a wall.
// kNoHit if there are no segments.
double SegmentClearance(std::span<const Segment> segments, const Segment& path);

// Number of `segments` that `path` intersects (a segment touched at an end
// point counts once, as any other).
int CountIntersections(std::span<const Segment> segments, const Segment& path);

// Sum of the segment lengths of an open polyline, metres.
double PolylineLength(const Polyline& polyline);

inline double Distance(Point2 a, Point2 b) {
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  return std::sqrt(dx * dx + dy * dy);
}

}  // namespace canary::sim

#endif  // CANARY_SIM_GEOMETRY_H_
