#include "mapping/planning/grid_planner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace canary::mapping {
namespace {

constexpr double kBig = 1e20;

// Felzenszwalb & Huttenlocher's 1-D squared distance transform of f
// (0 at sites, kBig elsewhere), in place. O(n).
void Edt1d(std::vector<double>& f, std::vector<double>& d,
           std::vector<int64_t>& v, std::vector<double>& z) {
  const int64_t n = static_cast<int64_t>(f.size());
  if (n == 0) return;
  d.resize(n);
  v.resize(n);
  z.resize(n + 1);
  int64_t k = 0;
  v[0] = 0;
  z[0] = -kBig;
  z[1] = kBig;
  for (int64_t q = 1; q < n; ++q) {
    double s;
    while (true) {
      const int64_t p = v[k];
      s = ((f[q] + static_cast<double>(q * q)) -
           (f[p] + static_cast<double>(p * p))) /
          (2.0 * static_cast<double>(q - p));
      if (s <= z[k] && k > 0) {
        --k;
        continue;
      }
      break;
    }
    if (s <= z[k]) {  // k == 0 and still dominated: replace.
      v[0] = q;
      z[0] = -kBig;
      z[1] = kBig;
      continue;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kBig;
  }
  k = 0;
  for (int64_t q = 0; q < n; ++q) {
    while (z[k + 1] < static_cast<double>(q)) ++k;
    const double dq = static_cast<double>(q - v[k]);
    d[q] = dq * dq + f[v[k]];
  }
  f.swap(d);
}

// Clearance from f (0 at occupied cells, kBig elsewhere): rows, then
// columns.
void FinishClearance(std::vector<double>& f, ClearanceRaster* r) {
  std::vector<double> line, d, z;
  std::vector<int64_t> v;
  for (int64_t y = 0; y < r->height; ++y) {
    line.assign(f.begin() + y * r->width, f.begin() + (y + 1) * r->width);
    Edt1d(line, d, v, z);
    std::copy(line.begin(), line.end(), f.begin() + y * r->width);
  }
  line.resize(static_cast<std::size_t>(r->height));
  for (int64_t x = 0; x < r->width; ++x) {
    for (int64_t y = 0; y < r->height; ++y) line[y] = f[y * r->width + x];
    Edt1d(line, d, v, z);
    for (int64_t y = 0; y < r->height; ++y) f[y * r->width + x] = line[y];
  }
  r->clearance_m.resize(f.size());
  for (std::size_t k = 0; k < f.size(); ++k) {
    r->clearance_m[k] = static_cast<float>(
        f[k] >= kBig / 2 ? 1e9 : std::sqrt(f[k]) * r->resolution_m);
  }
}

}  // namespace

ClearanceRaster BuildClearance(const MapServerImage& image,
                               const MapServerYaml& yaml) {
  ClearanceRaster r;
  r.resolution_m = yaml.resolution_m;
  r.ix0 =
      static_cast<int64_t>(std::llround(yaml.origin_x_m / yaml.resolution_m));
  r.iy0 =
      static_cast<int64_t>(std::llround(yaml.origin_y_m / yaml.resolution_m));
  r.width = image.width;
  r.height = image.height;
  const auto cells = static_cast<std::size_t>(r.width * r.height);
  std::vector<double> f(cells, kBig);
  r.known_free.assign(cells, 0);
  r.observed.assign(cells, 0);
  for (int64_t row = 0; row < r.height; ++row) {
    for (int64_t col = 0; col < r.width; ++col) {
      const double p =
          image.pixels[static_cast<std::size_t>(row * r.width + col)];
      const double occ = yaml.negate ? p / 255.0 : (255.0 - p) / 255.0;
      const auto k =
          static_cast<std::size_t>((r.height - 1 - row) * r.width + col);
      if (occ > yaml.occupied_thresh) f[k] = 0;
      if (occ < kMapServerFreeThresh) r.known_free[k] = 1;
      r.observed[k] = occ > yaml.occupied_thresh || occ < kMapServerFreeThresh;
    }
  }
  FinishClearance(f, &r);
  return r;
}

ClearanceRaster BuildClearance(const OccupancyGrid& grid,
                               const GridPlannerOptions& options) {
  ClearanceRaster r;
  r.resolution_m = grid.options().resolution_m;
  const auto box = grid.TileBounds();
  if (!box) return r;
  const auto tiles = grid.AllTiles();
  const int64_t n = grid.options().tile_cells;
  const int64_t tx0 = box->min.x, ty0 = box->min.y;
  if (box->width_tiles() * box->height_tiles() * n * n >
      options.max_raster_cells) {
    return r;  // Empty: planning on it is "no_path".
  }
  r.ix0 = tx0 * n;
  r.iy0 = ty0 * n;
  r.width = box->width_tiles() * n;
  r.height = box->height_tiles() * n;
  const auto cells = static_cast<std::size_t>(r.width * r.height);
  std::vector<double> f(cells, kBig);
  r.known_free.assign(cells, 0);
  r.observed.assign(cells, 0);
  const double occ = options.occupied_probability * 100;
  const double fre = options.free_probability * 100;
  for (const auto& t : tiles) {
    const auto bytes = grid.TileBytes(t);
    for (int64_t ly = 0; ly < n; ++ly) {
      for (int64_t lx = 0; lx < n; ++lx) {
        const uint8_t b = bytes[static_cast<std::size_t>(ly * n + lx)];
        if (b == OccupancyGrid::kUnknownByte) continue;
        const auto k = static_cast<std::size_t>(
            ((t.y - ty0) * n + ly) * r.width + (t.x - tx0) * n + lx);
        r.observed[k] = 1;
        if (b > occ) f[k] = 0;
        if (b <= fre) r.known_free[k] = 1;
      }
    }
  }
  FinishClearance(f, &r);
  return r;
}

void FillBeamGaps(ClearanceRaster* raster, int max_gap_cells) {
  ClearanceRaster& r = *raster;
  if (max_gap_cells < 1 || r.width < 3 || r.height < 3 ||
      r.observed.size() != r.known_free.size()) {
    return;
  }
  const int64_t w = r.width, h = r.height;
  auto free_at = [&](int64_t x, int64_t y) {
    return x >= 0 && y >= 0 && x < w && y < h &&
           r.known_free[static_cast<std::size_t>(y * w + x)] == 1;
  };
  constexpr int kDirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  std::vector<int64_t> fill;
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      const auto k = static_cast<std::size_t>(y * w + x);
      if (r.known_free[k] || r.clearance_m[k] <= 0) continue;
      bool between = false;
      for (const auto& d : kDirs) {
        int before = 0, after = 0;
        for (int s = 1; s <= max_gap_cells && !before; ++s) {
          if (free_at(x - s * d[0], y - s * d[1])) before = s;
        }
        for (int s = 1; s <= max_gap_cells && !after; ++s) {
          if (free_at(x + s * d[0], y + s * d[1])) after = s;
        }
        if (before && after && before + after - 1 <= max_gap_cells) {
          between = true;
          break;
        }
      }
      if (between) fill.push_back(static_cast<int64_t>(k));
    }
  }
  // After the scan, so filled cells do not fill further ones.
  for (int64_t k : fill) {
    r.known_free[static_cast<std::size_t>(k)] = 1;
    r.observed[static_cast<std::size_t>(k)] = 1;
  }
}

std::optional<Point2D> NearestPassable(const ClearanceRaster& r, Point2D p,
                                       double max_distance_m,
                                       const GridPlannerOptions& options) {
  const double res = r.resolution_m;
  if (!(res > 0) || r.width == 0 || !std::isfinite(p.x_m) ||
      !std::isfinite(p.y_m) || !(max_distance_m >= 0)) {
    return std::nullopt;
  }
  const double need = options.robot_radius_m + options.margin_m;
  const auto cx = static_cast<int64_t>(std::floor(p.x_m / res));
  const auto cy = static_cast<int64_t>(std::floor(p.y_m / res));
  const auto reach = static_cast<int64_t>(std::ceil(max_distance_m / res));
  std::optional<Point2D> best;
  double best_d = std::numeric_limits<double>::infinity();
  for (int64_t y = cy - reach; y <= cy + reach; ++y) {
    for (int64_t x = cx - reach; x <= cx + reach; ++x) {
      const int64_t k = r.Index(x, y);
      if (k < 0) continue;
      const auto i = static_cast<std::size_t>(k);
      if (r.clearance_m[i] < need ||
          !(options.unknown_is_passable || r.known_free[i])) {
        continue;
      }
      const Point2D c{(x + 0.5) * res, (y + 0.5) * res};
      const double d =
          x == cx && y == cy ? -1 : std::hypot(c.x_m - p.x_m, c.y_m - p.y_m);
      if (d <= max_distance_m && d < best_d) {
        best_d = d;
        best = d < 0 ? p : c;
      }
    }
  }
  return best;
}

Result<PlannedPath> PlanOnGrid(const ClearanceRaster& r, Point2D start,
                               Point2D goal, const GridPlannerOptions& options,
                               const std::function<bool()>& cancel) {
  const double res = r.resolution_m;
  const double need = options.robot_radius_m + options.margin_m;
  auto cell_of = [&](const Point2D& p) {
    return std::pair<int64_t, int64_t>{
        static_cast<int64_t>(std::floor(p.x_m / res)),
        static_cast<int64_t>(std::floor(p.y_m / res))};
  };
  auto passable = [&](int64_t k) {
    return k >= 0 && r.clearance_m[k] >= need &&
           (options.unknown_is_passable || r.known_free[k]);
  };
  if (res <= 0 || r.width == 0) return MakeError("no_path", "no map");
  for (double v : {start.x_m, start.y_m, goal.x_m, goal.y_m}) {
    if (!std::isfinite(v)) return MakeError("bad_argument", "not finite");
  }
  const auto [sx, sy] = cell_of(start);
  const auto [gx, gy] = cell_of(goal);
  const int64_t s = r.Index(sx, sy), g = r.Index(gx, gy);
  if (!passable(s)) {
    return MakeError("start_blocked",
                     "the start is off the map, unknown, or closer than " +
                         std::to_string(need) + " m to a wall");
  }
  if (!passable(g)) {
    return MakeError("goal_blocked",
                     "the goal is off the map, unknown, or closer than " +
                         std::to_string(need) + " m to a wall");
  }
  const auto cells = static_cast<std::size_t>(r.width * r.height);
  std::vector<float> cost(cells, std::numeric_limits<float>::infinity());
  std::vector<int64_t> from(cells, -1);
  std::vector<uint8_t> closed(cells, 0);
  auto h = [&](int64_t k) {
    const double dx =
        std::abs(static_cast<double>(k % r.width - (g % r.width)));
    const double dy = std::abs(static_cast<double>(k / r.width - g / r.width));
    return res * (std::max(dx, dy) + (std::sqrt(2.0) - 1) * std::min(dx, dy));
  };
  using Entry = std::pair<double, int64_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  cost[s] = 0;
  open.push({h(s), s});
  int64_t expansions = 0;
  const int64_t dxs[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  const int64_t dys[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    const auto [f, k] = open.top();
    open.pop();
    if (closed[k]) continue;
    closed[k] = 1;
    if (k == g) break;
    if (++expansions > options.max_expansions) {
      return MakeError("too_long", "over the expansion budget");
    }
    if ((expansions & 4095) == 1 && cancel && cancel()) {
      return MakeError("cancelled", "cancelled");
    }
    const int64_t x = k % r.width, y = k / r.width;
    for (int m = 0; m < 8; ++m) {
      const int64_t nx = x + dxs[m], ny = y + dys[m];
      if (nx < 0 || ny < 0 || nx >= r.width || ny >= r.height) continue;
      const int64_t nk = ny * r.width + nx;
      if (closed[nk] || !passable(nk)) continue;
      // No corner cutting between two blocked cells.
      if (m >= 4 &&
          (!passable(y * r.width + nx) || !passable(ny * r.width + x)))
        continue;
      const double step = m >= 4 ? res * std::sqrt(2.0) : res;
      const double c = cost[k] + step;
      if (c < cost[nk]) {
        cost[nk] = static_cast<float>(c);
        from[nk] = k;
        open.push({c + h(nk), nk});
      }
    }
  }
  if (!closed[g]) return MakeError("no_path", "no passable path");
  PlannedPath path;
  path.expansions = expansions;
  std::vector<int64_t> cells_on_path;
  for (int64_t k = g; k != -1; k = from[k]) cells_on_path.push_back(k);
  std::reverse(cells_on_path.begin(), cells_on_path.end());
  path.min_clearance_m = std::numeric_limits<double>::infinity();
  path.points.push_back(start);
  for (int64_t k : cells_on_path) {
    path.min_clearance_m =
        std::min<double>(path.min_clearance_m, r.clearance_m[k]);
    path.points.push_back(
        {(r.ix0 + k % r.width + 0.5) * res, (r.iy0 + k / r.width + 0.5) * res});
  }
  path.points.push_back(goal);
  for (std::size_t i = 1; i < path.points.size(); ++i) {
    path.length_m += std::hypot(path.points[i].x_m - path.points[i - 1].x_m,
                                path.points[i].y_m - path.points[i - 1].y_m);
  }
  return path;
}

}  // namespace canary::mapping
