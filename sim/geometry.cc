#include "sim/geometry.h"

#include <algorithm>
#include <cmath>

namespace canary::sim {
namespace {

double Cross(double ax, double ay, double bx, double by) {
  return ax * by - ay * bx;
}

// > 0 if c lies left of a->b, < 0 right, 0 on the line.
double Orientation(Point2 a, Point2 b, Point2 c) {
  return Cross(b.x_m - a.x_m, b.y_m - a.y_m, c.x_m - a.x_m, c.y_m - a.y_m);
}

// For c collinear with a and b: true if c lies within their bounding box.
bool WithinBox(Point2 a, Point2 b, Point2 c) {
  return c.x_m >= std::min(a.x_m, b.x_m) && c.x_m <= std::max(a.x_m, b.x_m) &&
         c.y_m >= std::min(a.y_m, b.y_m) && c.y_m <= std::max(a.y_m, b.y_m);
}

int Sign(double v) { return (v > 0) - (v < 0); }

}  // namespace

void AppendPolygonEdges(const Polygon& polygon, std::vector<Segment>* out) {
  const std::size_t n = polygon.size();
  if (n < 2) return;
  for (std::size_t i = 0; i < n; ++i) {
    out->push_back(Segment{polygon[i], polygon[(i + 1) % n]});
  }
}

void AppendPolylineSegments(const Polyline& polyline,
                            std::vector<Segment>* out) {
  for (std::size_t i = 0; i + 1 < polyline.size(); ++i) {
    out->push_back(Segment{polyline[i], polyline[i + 1]});
  }
}

RayHit CastRay(std::span<const Segment> segments, Point2 origin,
               double angle_rad, double max_range_m) {
  const double dx = std::cos(angle_rad), dy = std::sin(angle_rad);
  RayHit best;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const Segment& s = segments[i];
    const double ex = s.b.x_m - s.a.x_m, ey = s.b.y_m - s.a.y_m;
    const double denom = Cross(dx, dy, ex, ey);
    const double length = std::hypot(ex, ey);
    if (length <= 0 || std::abs(denom) < 1e-12 * length) continue;  // Parallel.
    const double ox = s.a.x_m - origin.x_m, oy = s.a.y_m - origin.y_m;
    const double t = Cross(ox, oy, ex, ey) / denom;  // Along the ray.
    const double u = Cross(ox, oy, dx, dy) / denom;  // Along the segment.
    if (t <= 0 || u < 0 || u > 1) continue;
    if (t < best.range_m && t <= max_range_m) {
      best.range_m = t;
      best.segment = i;
      best.cos_incidence = std::abs(denom) / length;
    }
  }
  return best;
}

bool PointInPolygon(const Polygon& polygon, Point2 p) {
  bool inside = false;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Point2& a = polygon[i];
    const Point2& b = polygon[j];
    if ((a.y_m > p.y_m) != (b.y_m > p.y_m)) {
      const double x_cross =
          a.x_m + (p.y_m - a.y_m) * (b.x_m - a.x_m) / (b.y_m - a.y_m);
      if (p.x_m < x_cross) inside = !inside;
    }
  }
  return inside;
}

double DistanceToSegment(Point2 p, const Segment& segment) {
  const double ex = segment.b.x_m - segment.a.x_m;
  const double ey = segment.b.y_m - segment.a.y_m;
  const double len2 = ex * ex + ey * ey;
  double u = 0;
  if (len2 > 0) {
    u = ((p.x_m - segment.a.x_m) * ex + (p.y_m - segment.a.y_m) * ey) / len2;
    u = std::clamp(u, 0.0, 1.0);
  }
  return Distance(p, Point2{segment.a.x_m + u * ex, segment.a.y_m + u * ey});
}

double DistanceToNearestWall(std::span<const Segment> segments, Point2 p) {
  double best = kNoHit;
  for (const Segment& s : segments)
    best = std::min(best, DistanceToSegment(p, s));
  return best;
}

bool SegmentsIntersect(const Segment& a, const Segment& b) {
  const int o1 = Sign(Orientation(a.a, a.b, b.a));
  const int o2 = Sign(Orientation(a.a, a.b, b.b));
  const int o3 = Sign(Orientation(b.a, b.b, a.a));
  const int o4 = Sign(Orientation(b.a, b.b, a.b));
  if (o1 != o2 && o3 != o4) return true;
  // Collinear cases: an end point of one lies on the other.
  if (o1 == 0 && WithinBox(a.a, a.b, b.a)) return true;
  if (o2 == 0 && WithinBox(a.a, a.b, b.b)) return true;
  if (o3 == 0 && WithinBox(b.a, b.b, a.a)) return true;
  if (o4 == 0 && WithinBox(b.a, b.b, a.b)) return true;
  return false;
}

double SegmentDistance(const Segment& a, const Segment& b) {
  if (SegmentsIntersect(a, b)) return 0;
  // Disjoint segments: the closest pair always includes an end point.
  return std::min({DistanceToSegment(a.a, b), DistanceToSegment(a.b, b),
                   DistanceToSegment(b.a, a), DistanceToSegment(b.b, a)});
}

double SegmentClearance(std::span<const Segment> segments,
                        const Segment& path) {
  double best = kNoHit;
  for (const Segment& s : segments)
    best = std::min(best, SegmentDistance(path, s));
  return best;
}

int CountIntersections(std::span<const Segment> segments, const Segment& path) {
  int n = 0;
  for (const Segment& s : segments) n += SegmentsIntersect(path, s) ? 1 : 0;
  return n;
}

double PolylineLength(const Polyline& polyline) {
  double total = 0;
  for (std::size_t i = 0; i + 1 < polyline.size(); ++i) {
    total += Distance(polyline[i], polyline[i + 1]);
  }
  return total;
}

}  // namespace canary::sim
