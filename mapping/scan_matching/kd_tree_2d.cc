#include "mapping/scan_matching/kd_tree_2d.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace canary::mapping {

namespace {

double Coordinate(const Point2D& p, int depth) {
  return depth % 2 == 0 ? p.x_m : p.y_m;
}

double DistanceSq(const Point2D& a, const Point2D& b) {
  const double dx = a.x_m - b.x_m, dy = a.y_m - b.y_m;
  return dx * dx + dy * dy;
}

}  // namespace

KdTree2D::KdTree2D(std::vector<Point2D> points) : points_(std::move(points)) {
  order_.reserve(points_.size());
  for (std::size_t i = 0; i < points_.size(); ++i) {
    if (std::isfinite(points_[i].x_m) && std::isfinite(points_[i].y_m))
      order_.push_back(static_cast<uint32_t>(i));
  }
  Build(0, order_.size(), 0);
}

void KdTree2D::Build(std::size_t begin, std::size_t end, int depth) {
  // A median split: the depth is log2(n), 17 for 100,000 points.
  if (end - begin <= 1) return;
  const std::size_t mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + static_cast<std::ptrdiff_t>(begin),
                   order_.begin() + static_cast<std::ptrdiff_t>(mid),
                   order_.begin() + static_cast<std::ptrdiff_t>(end),
                   [&](uint32_t a, uint32_t b) {
                     return Coordinate(points_[a], depth) <
                            Coordinate(points_[b], depth);
                   });
  Build(begin, mid, depth + 1);
  Build(mid + 1, end, depth + 1);
}

bool KdTree2D::Nearest(const Point2D& query, double max_distance_m,
                       Neighbour* out) const {
  auto found = KNearest(query, 1, max_distance_m);
  if (found.empty()) return false;
  *out = found.front();
  return true;
}

std::vector<KdTree2D::Neighbour> KdTree2D::KNearest(
    const Point2D& query, std::size_t k, double max_distance_m) const {
  std::vector<Neighbour> best;
  if (k == 0 || order_.empty() || !std::isfinite(query.x_m) ||
      !std::isfinite(query.y_m) || !(max_distance_m > 0)) {
    return best;
  }
  best.reserve(k + 1);
  double bound_sq = max_distance_m * max_distance_m;
  Search(0, order_.size(), 0, query, k, &best, &bound_sq);
  return best;
}

void KdTree2D::Search(std::size_t begin, std::size_t end, int depth,
                      const Point2D& query, std::size_t k,
                      std::vector<Neighbour>* best, double* bound_sq) const {
  if (begin >= end) return;
  const std::size_t mid = begin + (end - begin) / 2;
  const uint32_t index = order_[mid];
  const Point2D& node = points_[index];
  const double d_sq = DistanceSq(node, query);
  if (d_sq <= *bound_sq) {
    // Kept sorted, nearest first; k is small (1 to 10).
    auto it = std::upper_bound(
        best->begin(), best->end(), d_sq,
        [](double d, const Neighbour& n) { return d < n.distance_sq_m2; });
    best->insert(it, {index, d_sq});
    if (best->size() > k) best->pop_back();
    if (best->size() == k) *bound_sq = best->back().distance_sq_m2;
  }
  const double delta = Coordinate(query, depth) - Coordinate(node, depth);
  const bool left_first = delta < 0;
  if (left_first) {
    Search(begin, mid, depth + 1, query, k, best, bound_sq);
  } else {
    Search(mid + 1, end, depth + 1, query, k, best, bound_sq);
  }
  // The other side can only help if the splitting line is within the bound.
  if (delta * delta <= *bound_sq) {
    if (left_first) {
      Search(mid + 1, end, depth + 1, query, k, best, bound_sq);
    } else {
      Search(begin, mid, depth + 1, query, k, best, bound_sq);
    }
  }
}

}  // namespace canary::mapping
