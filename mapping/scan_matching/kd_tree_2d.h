// A static 2D k-d tree for nearest-neighbour queries on the points of one
// scan (or one local map): built once in O(n log n), queried in O(log n) on
// average. Points are copied in; indices returned refer to the input order.
#ifndef CANARY_MAPPING_SCAN_MATCHING_KD_TREE_2D_H_
#define CANARY_MAPPING_SCAN_MATCHING_KD_TREE_2D_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "mapping/scan_matching/point_2d.h"

namespace canary::mapping {

class KdTree2D {
 public:
  KdTree2D() = default;
  // Non-finite points are left out of the tree (never returned).
  explicit KdTree2D(std::vector<Point2D> points);

  struct Neighbour {
    std::size_t index = 0;  // Into the points given to the constructor.
    double distance_sq_m2 = 0;
  };

  // The nearest point to 'query' within 'max_distance_m', if any.
  bool Nearest(const Point2D& query, double max_distance_m,
               Neighbour* out) const;
  // Up to 'k' nearest points within 'max_distance_m', nearest first.
  std::vector<Neighbour> KNearest(const Point2D& query, std::size_t k,
                                  double max_distance_m) const;

  const std::vector<Point2D>& points() const { return points_; }
  std::size_t size() const { return order_.size(); }

 private:
  void Build(std::size_t begin, std::size_t end, int depth);
  void Search(std::size_t begin, std::size_t end, int depth,
              const Point2D& query, std::size_t k, std::vector<Neighbour>* best,
              double* bound_sq) const;

  std::vector<Point2D> points_;
  // A permutation of point indices laid out as an implicit tree: the median
  // of [begin, end) is the node, split on x at even depths and y at odd.
  std::vector<uint32_t> order_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SCAN_MATCHING_KD_TREE_2D_H_
