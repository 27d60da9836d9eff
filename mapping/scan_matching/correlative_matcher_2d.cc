#include "mapping/scan_matching/correlative_matcher_2d.h"

#include <algorithm>
#include <cmath>

namespace canary::mapping {
namespace {

// More than 8,000 x 8,000 cells (64 MB a level) is not a window.
constexpr int64_t kMaxGridCells = int64_t{8000} * 8000;

// The map around the window as occupancy percent per cell (unknown 0; the
// largest of each cell's 3 x 3 neighbourhood), and its max-pooled levels: level
// d at (x, y) is the largest level-0 value in the 2^d x 2^d block whose lowest
// corner is (x, y). Outside: 0.
class BoundGrids {
 public:
  BoundGrids(const OccupancyGrid& map, const CellIndex& lo, const CellIndex& hi,
             int depth)
      : origin_(lo),
        width_(hi.x - lo.x + 1),
        height_(hi.y - lo.y + 1),
        levels_(static_cast<std::size_t>(depth) + 1) {
    levels_[0].assign(static_cast<std::size_t>(width_ * height_), 0);
    const int64_t n = map.options().tile_cells;
    const TileIndex t0 = map.TileOf(lo), t1 = map.TileOf(hi);
    for (int64_t ty = t0.y; ty <= t1.y; ++ty) {
      for (int64_t tx = t0.x; tx <= t1.x; ++tx) {
        const std::vector<uint8_t> bytes = map.TileBytes({tx, ty});
        for (int64_t ly = 0; ly < n; ++ly) {
          const int64_t y = ty * n + ly - origin_.y;
          if (y < 0 || y >= height_) continue;
          for (int64_t lx = 0; lx < n; ++lx) {
            const int64_t x = tx * n + lx - origin_.x;
            if (x < 0 || x >= width_) continue;
            const uint8_t b = bytes[static_cast<std::size_t>(ly * n + lx)];
            if (b != OccupancyGrid::kUnknownByte)
              levels_[0][static_cast<std::size_t>(y * width_ + x)] = b;
          }
        }
      }
    }
    // Level 0 forgives a cell: an end point next to a wall cell (noise, or
    // the cell boundary between them) scores as on it.
    levels_[0] = Dilated(levels_[0]);
    for (int d = 1; d <= depth; ++d) {
      const int64_t s = int64_t{1} << (d - 1);
      const std::vector<uint8_t>& below =
          levels_[static_cast<std::size_t>(d - 1)];
      std::vector<uint8_t>& level = levels_[static_cast<std::size_t>(d)];
      level.assign(below.size(), 0);
      for (int64_t y = 0; y < height_; ++y) {
        for (int64_t x = 0; x < width_; ++x) {
          uint8_t m = below[static_cast<std::size_t>(y * width_ + x)];
          if (x + s < width_)
            m = std::max(m,
                         below[static_cast<std::size_t>(y * width_ + x + s)]);
          if (y + s < height_) {
            m = std::max(m,
                         below[static_cast<std::size_t>((y + s) * width_ + x)]);
            if (x + s < width_)
              m = std::max(
                  m, below[static_cast<std::size_t>((y + s) * width_ + x + s)]);
          }
          level[static_cast<std::size_t>(y * width_ + x)] = m;
        }
      }
    }
  }

  const CellIndex& origin() const { return origin_; }
  int depth() const { return static_cast<int>(levels_.size()) - 1; }
  std::size_t bytes() const {
    return levels_.size() * static_cast<std::size_t>(width_ * height_);
  }

  uint8_t At(int d, int64_t x, int64_t y) const {
    // A block that starts below the grid but reaches into it is bounded by
    // the block at the grid's edge, which covers all of its part inside.
    const int64_t size = int64_t{1} << d;
    if (x < 0) {
      if (x + size <= 0) return 0;
      x = 0;
    }
    if (y < 0) {
      if (y + size <= 0) return 0;
      y = 0;
    }
    if (x >= width_ || y >= height_) return 0;
    return levels_[static_cast<std::size_t>(d)]
                  [static_cast<std::size_t>(y * width_ + x)];
  }

 private:
  CellIndex origin_;
  int64_t width_, height_;
  std::vector<std::vector<uint8_t>> levels_;

  // Each cell the largest value of its 3 x 3 neighbourhood.
  std::vector<uint8_t> Dilated(const std::vector<uint8_t>& in) const {
    std::vector<uint8_t> rows(in.size(), 0), out(in.size(), 0);
    for (int64_t y = 0; y < height_; ++y) {
      for (int64_t x = 0; x < width_; ++x) {
        uint8_t m = 0;
        for (int64_t i = std::max<int64_t>(0, x - 1);
             i <= std::min(width_ - 1, x + 1); ++i)
          m = std::max(m, in[static_cast<std::size_t>(y * width_ + i)]);
        rows[static_cast<std::size_t>(y * width_ + x)] = m;
      }
    }
    for (int64_t y = 0; y < height_; ++y) {
      for (int64_t x = 0; x < width_; ++x) {
        uint8_t m = 0;
        for (int64_t j = std::max<int64_t>(0, y - 1);
             j <= std::min(height_ - 1, y + 1); ++j)
          m = std::max(m, rows[static_cast<std::size_t>(j * width_ + x)]);
        out[static_cast<std::size_t>(y * width_ + x)] = m;
      }
    }
    return out;
  }
};

struct Candidate {
  std::size_t yaw_index = 0;
  int64_t dx = 0, dy = 0;  // Offset in cells.
  int64_t score = 0;       // Sum of percent over the points.
};

class Search {
 public:
  Search(const BoundGrids& grids,
         const std::vector<std::vector<CellIndex>>& cells_per_yaw,
         int64_t window_cells, int64_t threshold)
      : grids_(grids),
        cells_per_yaw_(cells_per_yaw),
        window_cells_(window_cells),
        best_{0, 0, 0, threshold} {}

  // From now on only offsets further than radius_cells from (dx, dy) count.
  void Exclude(int64_t dx, int64_t dy, double radius_cells) {
    exclude_ = true;
    exclude_dx_ = dx;
    exclude_dy_ = dy;
    exclude_r2_ = radius_cells * radius_cells;
  }

  // Every offset of the 2^d block at 'c' is excluded.
  bool Excluded(int d, const Candidate& c) const {
    if (!exclude_) return false;
    const int64_t last = (int64_t{1} << d) - 1;
    const auto far = [last](int64_t lo, int64_t centre) {
      return static_cast<double>(
          std::max(std::abs(lo - centre), std::abs(lo + last - centre)));
    };
    const double fx = far(c.dx, exclude_dx_), fy = far(c.dy, exclude_dy_);
    return fx * fx + fy * fy <= exclude_r2_;
  }

  int64_t Score(int d, const Candidate& c) {
    scored_++;
    int64_t sum = 0;
    for (const CellIndex& cell : cells_per_yaw_[c.yaw_index])
      sum += grids_.At(d, cell.x + c.dx, cell.y + c.dy);
    return sum;
  }

  // Depth first, best child first; a branch whose bound is not above the
  // best leaf so far cannot hold a better one.
  void Descend(const Candidate& c, int d) {
    if (d == 0) {
      if (c.score > best_.score && !Excluded(0, c)) {
        best_ = c;
        found_ = true;
      }
      return;
    }
    const int64_t s = int64_t{1} << (d - 1);
    Candidate children[4];
    int n = 0;
    for (int64_t a = 0; a < 2; ++a) {
      for (int64_t b = 0; b < 2; ++b) {
        Candidate child{c.yaw_index, c.dx + a * s, c.dy + b * s, 0};
        if (child.dx > window_cells_ || child.dy > window_cells_) continue;
        if (Excluded(d - 1, child)) continue;
        child.score = Score(d - 1, child);
        children[n++] = child;
      }
    }
    // Best first (an insertion sort: at most four).
    for (int i = 1; i < n; ++i) {
      for (int j = i; j > 0 && children[j].score > children[j - 1].score; --j)
        std::swap(children[j], children[j - 1]);
    }
    for (int i = 0; i < n && children[i].score > best_.score; ++i)
      Descend(children[i], d - 1);
  }

  const Candidate& best() const { return best_; }
  bool found() const { return found_; }
  int64_t scored() const { return scored_; }

 private:
  const BoundGrids& grids_;
  const std::vector<std::vector<CellIndex>>& cells_per_yaw_;
  int64_t window_cells_;
  Candidate best_;
  bool found_ = false;
  int64_t scored_ = 0;
  bool exclude_ = false;
  int64_t exclude_dx_ = 0, exclude_dy_ = 0;
  double exclude_r2_ = 0;
};

// The points within range, evenly thinned to at most max_points, and the
// farthest one's range; nullopt when fewer than three are left.
struct UsablePoints {
  std::vector<Point2D> points;
  double farthest_m = 0;
};

bool UsableOptions(const Pose2D& guess_in_map,
                   const CorrelativeMatcherOptions& options) {
  return IsFinite(guess_in_map) && options.linear_window_m >= 0 &&
         options.angular_window_rad >= 0 && options.max_range_m > 0 &&
         options.depth >= 0 && options.depth <= 12 && options.max_points >= 1 &&
         !std::isnan(options.ambiguity_radius_m) &&
         std::isfinite(options.ambiguity_fraction);
}

std::optional<UsablePoints> SelectPoints(
    const std::vector<Point2D>& points_in_sensor,
    const CorrelativeMatcherOptions& options) {
  UsablePoints usable;
  std::vector<Point2D>& points = usable.points;
  for (const Point2D& p : points_in_sensor) {
    const double r = std::hypot(p.x_m, p.y_m);
    if (!std::isfinite(r) || r > options.max_range_m) continue;
    points.push_back(p);
    usable.farthest_m = std::max(usable.farthest_m, r);
  }
  points = ThinPoints(
      points, points.size() / static_cast<std::size_t>(options.max_points) + 1);
  if (points.size() < 3 || usable.farthest_m <= 0) return std::nullopt;
  return usable;
}

// The search proper over 'grids' (built with options.depth levels).
std::optional<CorrelativeMatch> Match(const OccupancyGrid& map,
                                      const BoundGrids& grids,
                                      const UsablePoints& usable,
                                      const Pose2D& guess_in_map,
                                      const CorrelativeMatcherOptions& options,
                                      const std::function<bool()>& cancel) {
  const std::vector<Point2D>& points = usable.points;
  const double farthest_m = usable.farthest_m;
  const CellIndex lo = grids.origin();
  const double res = map.options().resolution_m;
  // The yaw step moves the farthest point by about one cell.
  const double yaw_step_rad =
      std::max(std::acos(std::clamp(
                   1.0 - res * res / (2 * farthest_m * farthest_m), -1.0, 1.0)),
               1e-4);
  const auto yaw_steps = static_cast<int64_t>(
      std::ceil(options.angular_window_rad / yaw_step_rad));
  const auto window_cells =
      static_cast<int64_t>(std::ceil(options.linear_window_m / res));
  const int64_t block = int64_t{1} << options.depth;

  std::vector<std::vector<CellIndex>> cells_per_yaw;
  std::vector<double> yaws;
  for (int64_t k = -yaw_steps; k <= yaw_steps; ++k) {
    const double yaw =
        guess_in_map.yaw_rad + static_cast<double>(k) * yaw_step_rad;
    const double c = std::cos(yaw), s = std::sin(yaw);
    std::vector<CellIndex> cells;
    cells.reserve(points.size());
    for (const Point2D& p : points) {
      const CellIndex cell =
          map.CellOf(guess_in_map.x_m + c * p.x_m - s * p.y_m,
                     guess_in_map.y_m + s * p.x_m + c * p.y_m);
      cells.push_back({cell.x - lo.x, cell.y - lo.y});
    }
    cells_per_yaw.push_back(std::move(cells));
    yaws.push_back(yaw);
  }

  const auto n = static_cast<int64_t>(points.size());
  // Sums are in percent: a score above min_score sums above this.
  const auto threshold =
      static_cast<int64_t>(std::floor(options.min_score * 100.0 * n));
  Search search(grids, cells_per_yaw, window_cells, threshold);
  std::vector<Candidate> top;
  for (std::size_t k = 0; k < cells_per_yaw.size(); ++k) {
    for (int64_t dx = -window_cells; dx <= window_cells; dx += block) {
      for (int64_t dy = -window_cells; dy <= window_cells; dy += block) {
        Candidate c{k, dx, dy, 0};
        c.score = search.Score(options.depth, c);
        if (c.score > threshold) top.push_back(c);
      }
    }
  }
  std::sort(top.begin(), top.end(), [](const Candidate& l, const Candidate& r) {
    return l.score > r.score;
  });
  for (const Candidate& c : top) {
    if (c.score <= search.best().score) break;
    if (cancel && cancel()) return std::nullopt;
    search.Descend(c, options.depth);
  }
  if (!search.found()) return std::nullopt;
  const Candidate& best = search.best();
  const auto pose_of = [&](const Candidate& c) {
    return Pose2D{guess_in_map.x_m + static_cast<double>(c.dx) * res,
                  guess_in_map.y_m + static_cast<double>(c.dy) * res,
                  NormalizeAngle(yaws[c.yaw_index])};
  };
  const auto score_of = [n](const Candidate& c) {
    return static_cast<double>(c.score) / (100.0 * static_cast<double>(n));
  };
  CorrelativeMatch match;
  match.pose_in_map = pose_of(best);
  match.score = score_of(best);
  match.scored = search.scored();
  const auto last_yaw = static_cast<std::size_t>(2 * yaw_steps);
  match.on_window_edge =
      std::abs(best.dx) >= window_cells - 1 ||
      std::abs(best.dy) >= window_cells - 1 ||
      (yaw_steps > 0 && (best.yaw_index == 0 || best.yaw_index == last_yaw));
  if (options.ambiguity_radius_m > 0) {
    // The same search again, away from the best and above the bar.
    // No pose outscores the best: a fraction above 1 finds none.
    const double fraction = std::clamp(options.ambiguity_fraction, 0.0, 1.0);
    const auto bar = std::max(
        threshold, static_cast<int64_t>(
                       std::floor(fraction * static_cast<double>(best.score))));
    Search second(grids, cells_per_yaw, window_cells, bar);
    second.Exclude(best.dx, best.dy, options.ambiguity_radius_m / res);
    for (const Candidate& c : top) {
      if (c.score <= second.best().score) break;
      if (cancel && cancel()) return std::nullopt;
      if (!second.Excluded(options.depth, c)) second.Descend(c, options.depth);
    }
    match.scored += second.scored();
    if (second.found()) {
      match.runner_up_in_map = pose_of(second.best());
      match.runner_up_score = score_of(second.best());
    }
  }
  return match;
}

}  // namespace

std::optional<CorrelativeMatch> MatchCorrelative(
    const OccupancyGrid& map, const std::vector<Point2D>& points_in_sensor,
    const Pose2D& guess_in_map, const CorrelativeMatcherOptions& options,
    const std::function<bool()>& cancel) {
  if (!UsableOptions(guess_in_map, options)) return std::nullopt;
  const std::optional<UsablePoints> usable =
      SelectPoints(points_in_sensor, options);
  if (!usable) return std::nullopt;
  const double res = map.options().resolution_m;
  const int64_t block = int64_t{1} << options.depth;
  const double reach_m = options.linear_window_m + usable->farthest_m + 2 * res;
  const CellIndex lo =
      map.CellOf(guess_in_map.x_m - reach_m, guess_in_map.y_m - reach_m);
  CellIndex hi =
      map.CellOf(guess_in_map.x_m + reach_m, guess_in_map.y_m + reach_m);
  hi.x += block;  // The coarsest blocks reach this far past the window.
  hi.y += block;
  if ((hi.x - lo.x + 1) * (hi.y - lo.y + 1) > kMaxGridCells)
    return std::nullopt;
  const BoundGrids grids(map, lo, hi, options.depth);
  return Match(map, grids, *usable, guess_in_map, options, cancel);
}

struct CorrelativeMatcher2D::Grids {
  BoundGrids bounds;
};

CorrelativeMatcher2D::CorrelativeMatcher2D(const OccupancyGrid& map, int depth)
    : map_(map), depth_(std::clamp(depth, 0, 12)) {
  const std::vector<TileIndex> tiles = map_.AllTiles();
  if (tiles.empty()) return;
  TileIndex t0 = tiles.front(), t1 = tiles.front();
  for (const TileIndex& t : tiles) {
    t0 = {std::min(t0.x, t.x), std::min(t0.y, t.y)};
    t1 = {std::max(t1.x, t.x), std::max(t1.y, t.y)};
  }
  const int64_t n = map_.options().tile_cells;
  // One cell of dilation beyond the known cells, and the coarsest blocks
  // reach 2^depth past them.
  const CellIndex lo{t0.x * n - 1, t0.y * n - 1};
  const CellIndex hi{(t1.x + 1) * n + (int64_t{1} << depth_),
                     (t1.y + 1) * n + (int64_t{1} << depth_)};
  if ((hi.x - lo.x + 1) * (hi.y - lo.y + 1) > kMaxGridCells) return;
  grids_ =
      std::make_shared<const Grids>(Grids{BoundGrids(map_, lo, hi, depth_)});
}

std::optional<CorrelativeMatch> CorrelativeMatcher2D::Match(
    const std::vector<Point2D>& points_in_sensor, const Pose2D& guess_in_map,
    CorrelativeMatcherOptions options,
    const std::function<bool()>& cancel) const {
  options.depth = depth_;
  if (grids_ == nullptr || !UsableOptions(guess_in_map, options))
    return std::nullopt;
  const std::optional<UsablePoints> usable =
      SelectPoints(points_in_sensor, options);
  if (!usable) return std::nullopt;
  return mapping::Match(map_, grids_->bounds, *usable, guess_in_map, options,
                        cancel);
}

std::size_t CorrelativeMatcher2D::bytes() const {
  return grids_ == nullptr ? 0 : grids_->bounds.bytes();
}

}  // namespace canary::mapping
