#include "sim/geometry.h"

#include <algorithm>
#include <cmath>

namespace canary::sim {
namespace {

double Cross(double ax, double ay, double bx, double by) {
  return ax * by - ay * bx;
}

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

double PolylineLength(const Polyline& polyline) {
  double total = 0;
  for (std::size_t i = 0; i + 1 < polyline.size(); ++i) {
    total += Distance(polyline[i], polyline[i + 1]);
  }
  return total;
}

}  // namespace canary::sim
