#include "mapping/clustering/object_map.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

namespace canary::mapping {
namespace {

// Points hashed on a square grid of 'cell_m', for neighbour queries.
class PointHash {
 public:
  PointHash(double cell_m) : cell_m_(cell_m) {}
  void Add(const Point2D& p, int value) {
    cells_[Key(Cell(p.x_m), Cell(p.y_m))].push_back({p, value});
  }
  // f(point, value) for every point within the 3 x 3 cells around p.
  template <class F>
  void Near(const Point2D& p, F&& f) const {
    const int64_t cx = Cell(p.x_m), cy = Cell(p.y_m);
    for (int64_t dy = -1; dy <= 1; ++dy) {
      for (int64_t dx = -1; dx <= 1; ++dx) {
        auto it = cells_.find(Key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (const auto& [q, v] : it->second) f(q, v);
      }
    }
  }

 private:
  int64_t Cell(double v) const {
    return static_cast<int64_t>(std::floor(v / cell_m_));
  }
  static int64_t Key(int64_t x, int64_t y) {
    return (x << 32) ^ (y & 0xffffffffLL);
  }
  double cell_m_;
  std::unordered_map<int64_t, std::vector<std::pair<Point2D, int>>> cells_;
};

}  // namespace

std::vector<Point2D> OccupiedCellCentres(const OccupancyGrid& grid,
                                         double probability) {
  std::vector<Point2D> out;
  const int64_t n = grid.options().tile_cells;
  const double res = grid.options().resolution_m;
  const double min_percent = probability * 100;
  for (const TileIndex& t : grid.AllTiles()) {
    const auto bytes = grid.TileBytes(t);  // Percent, row 0 the lowest y.
    for (int64_t ly = 0; ly < n; ++ly) {
      for (int64_t lx = 0; lx < n; ++lx) {
        const uint8_t b = bytes[static_cast<std::size_t>(ly * n + lx)];
        if (b == OccupancyGrid::kUnknownByte || b <= min_percent) continue;
        out.push_back({(t.x * n + lx + 0.5) * res, (t.y * n + ly + 0.5) * res});
      }
    }
  }
  return out;
}

Result<std::vector<MapObject>> FindObjects(std::span<const Point2D> occupied,
                                           const ObjectMapOptions& options,
                                           const CancelFn& cancel) {
  if (!(options.rectangle_m > 0) || !(options.merge_distance_m > 0) ||
      options.max_points_per_rectangle < 1) {
    return MakeError("bad_argument",
                     "rectangles, merge distance and point budget must be "
                     "positive");
  }
  for (const auto& p : occupied) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) {
      return MakeError("bad_point", "a point is not finite");
    }
  }
  // The rectangles' points.
  std::map<std::pair<int64_t, int64_t>, std::vector<std::size_t>> rects;
  for (std::size_t i = 0; i < occupied.size(); ++i) {
    rects[{static_cast<int64_t>(
               std::floor(occupied[i].x_m / options.rectangle_m)),
           static_cast<int64_t>(
               std::floor(occupied[i].y_m / options.rectangle_m))}]
        .push_back(i);
  }
  // Cluster each; label every point with a global cluster number.
  std::vector<int> cluster_of(occupied.size(), -1);
  int next = 0;
  for (const auto& [key, members] : rects) {
    const std::size_t step = std::max<std::size_t>(
        1, (members.size() + options.max_points_per_rectangle - 1) /
               options.max_points_per_rectangle);
    std::vector<Point2D> sample;
    for (std::size_t j = 0; j < members.size(); j += step) {
      sample.push_back(occupied[members[j]]);
    }
    auto c = ClusterObjects(sample, options.clustering, cancel);
    if (!c) return Unexpected{c.error()};
    const int k = static_cast<int>(c->clusters.size());
    // Every point to the cluster of its nearest sampled point.
    PointHash hash(options.rectangle_m / 20);
    for (std::size_t j = 0; j < sample.size(); ++j) {
      hash.Add(sample[j], c->labels[j]);
    }
    for (std::size_t m : members) {
      double best = INFINITY;
      int label = 0;
      hash.Near(occupied[m], [&](const Point2D& q, int v) {
        const double d =
            std::hypot(q.x_m - occupied[m].x_m, q.y_m - occupied[m].y_m);
        if (d < best) {
          best = d;
          label = v;
        }
      });
      if (!std::isfinite(best)) {  // Far from the sample: the nearest mean.
        for (int j = 0; j < k; ++j) {
          const double d =
              std::hypot(c->clusters[j].mean_x_m - occupied[m].x_m,
                         c->clusters[j].mean_y_m - occupied[m].y_m);
          if (d < best) {
            best = d;
            label = j;
          }
        }
      }
      cluster_of[m] = next + label;
    }
    next += k;
  }
  // Objects: the points joined through neighbours within merge_distance_m
  // (one rectangle or across a border); a cluster spanning two objects
  // gives a part to each.
  const std::size_t n = occupied.size();
  std::vector<std::size_t> root(n);
  for (std::size_t i = 0; i < n; ++i) root[i] = i;
  auto find = [&](std::size_t x) {
    while (root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  PointHash all(options.merge_distance_m);
  for (std::size_t i = 0; i < n; ++i) {
    all.Add(occupied[i], static_cast<int>(i));
  }
  for (std::size_t i = 0; i < n; ++i) {
    all.Near(occupied[i], [&](const Point2D& q, int j) {
      if (std::hypot(q.x_m - occupied[i].x_m, q.y_m - occupied[i].y_m) <=
          options.merge_distance_m) {
        root[find(i)] = find(static_cast<std::size_t>(j));
      }
    });
  }
  std::map<std::size_t, std::size_t> object_of_root;
  std::vector<MapObject> objects;
  std::map<std::pair<std::size_t, int>, std::vector<Point2D>> part_points;
  for (std::size_t i = 0; i < n; ++i) {
    auto [it, added] = object_of_root.try_emplace(find(i), objects.size());
    if (added) objects.emplace_back();
    objects[it->second].points.push_back(occupied[i]);
    part_points[{it->second, cluster_of[i]}].push_back(occupied[i]);
  }
  for (const auto& [key, pts] : part_points) {
    auto part = FitObjectShape(pts, options.shape);
    if (!part) return Unexpected{part.error()};
    objects[key.first].parts.push_back(*part);
  }
  for (auto& o : objects) {
    auto shape = FitObjectShape(o.points, options.shape);
    if (!shape) return Unexpected{shape.error()};
    o.shape = *shape;
  }
  return objects;
}

std::vector<ObjectChange> CompareObjects(const std::vector<MapObject>& before,
                                         const std::vector<MapObject>& after,
                                         double match_distance_m,
                                         double max_static_shift_m) {
  PointHash hash(std::max(match_distance_m, 1e-3));
  for (std::size_t i = 0; i < before.size(); ++i) {
    for (const auto& p : before[i].points) hash.Add(p, static_cast<int>(i));
  }
  std::vector<ObjectChange> out;
  for (const auto& o : after) {
    std::map<int, int> votes;
    for (const auto& p : o.points) {
      int hit = -1;
      double best = match_distance_m;
      hash.Near(p, [&](const Point2D& q, int v) {
        const double d = std::hypot(q.x_m - p.x_m, q.y_m - p.y_m);
        if (d <= best) {
          best = d;
          hit = v;
        }
      });
      if (hit >= 0) votes[hit]++;
    }
    ObjectChange c;
    int most = 0;
    for (const auto& [i, n] : votes) {
      if (n > most) {
        most = n;
        c.before = i;
      }
    }
    if (c.before < 0 || 2 * most < static_cast<int>(o.points.size())) {
      // Most of it is where nothing was: it came, or it moved a long way.
      c.kind = ObjectChange::Kind::kNew;
      c.before = -1;
    } else {
      const auto& b = before[static_cast<std::size_t>(c.before)].shape;
      c.shift_m = std::hypot(o.shape.centre_x_m - b.centre_x_m,
                             o.shape.centre_y_m - b.centre_y_m);
      c.kind = c.shift_m > max_static_shift_m ? ObjectChange::Kind::kMoved
                                              : ObjectChange::Kind::kStatic;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace canary::mapping
