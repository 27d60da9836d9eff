#include "mapping/grid/occupancy_grid.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace canary::mapping {
namespace {

float LogOdds(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }

int TileShift(int tile_cells) {
  if (tile_cells <= 0 || (tile_cells & (tile_cells - 1)) != 0) return -1;
  int shift = 0;
  while ((1 << shift) < tile_cells) ++shift;
  return shift;
}

int64_t FloorDiv(int64_t a, int64_t b) {
  int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

}  // namespace

OccupancyGrid::OccupancyGrid(const OccupancyGridOptions& options)
    : options_(options),
      tile_shift_(TileShift(options.tile_cells)),
      hit_log_odds_(LogOdds(options.hit_probability)),
      miss_log_odds_(LogOdds(options.miss_probability)),
      min_log_odds_(LogOdds(options.min_probability)),
      max_log_odds_(LogOdds(options.max_probability)) {}

OccupancyGrid::OccupancyGrid(const OccupancyGrid& other)
    : options_(other.options_),
      tile_shift_(other.tile_shift_),
      hit_log_odds_(other.hit_log_odds_),
      miss_log_odds_(other.miss_log_odds_),
      min_log_odds_(other.min_log_odds_),
      max_log_odds_(other.max_log_odds_),
      tiles_(other.tiles_),
      dirty_(other.dirty_) {
  // Its cached tile is shared now: a write through the cache would reach
  // this copy too.
  other.cached_tile_ = nullptr;
  other.cached_index_ = {INT64_MIN, INT64_MIN};
}

OccupancyGrid& OccupancyGrid::operator=(const OccupancyGrid& other) {
  if (this != &other) {
    OccupancyGrid copy(other);
    *this = std::move(copy);
  }
  return *this;
}

CellIndex OccupancyGrid::CellOf(double x_m, double y_m) const {
  return {static_cast<int64_t>(std::floor(x_m / options_.resolution_m)),
          static_cast<int64_t>(std::floor(y_m / options_.resolution_m))};
}

TileIndex OccupancyGrid::TileOf(const CellIndex& cell) const {
  // Shifting a negative value right rounds down (C++20), as FloorDiv does.
  if (tile_shift_ >= 0) return {cell.x >> tile_shift_, cell.y >> tile_shift_};
  return {FloorDiv(cell.x, options_.tile_cells),
          FloorDiv(cell.y, options_.tile_cells)};
}

OccupancyGrid::Tile* OccupancyGrid::MutableTile(const TileIndex& index) {
  if (cached_tile_ != nullptr && index == cached_index_) return cached_tile_;
  auto it = tiles_.find(index);
  if (it != tiles_.end()) {
    if (it->second.use_count() > 1)
      it->second = std::make_shared<Tile>(*it->second);  // Copy on write.
  } else {
    if (static_cast<int>(tiles_.size()) >= options_.max_tiles) return nullptr;
    const std::size_t n =
        static_cast<std::size_t>(options_.tile_cells) * options_.tile_cells;
    it = tiles_
             .emplace(index,
                      std::make_shared<Tile>(Tile{std::vector<float>(n, 0.0f),
                                                  std::vector<uint8_t>(n, 0)}))
             .first;
  }
  // Marked dirty here, once per switch of tile, not per cell written: the
  // hash insert per cell cost more than the cell update itself.
  dirty_.insert(index);
  cached_index_ = index;
  cached_tile_ = it->second.get();
  return cached_tile_;
}

const OccupancyGrid::Tile* OccupancyGrid::FindTile(
    const TileIndex& index) const {
  auto it = tiles_.find(index);
  return it == tiles_.end() ? nullptr : it->second.get();
}

void OccupancyGrid::CollectTiles(std::unordered_set<const void*>* out) const {
  for (const auto& [index, tile] : tiles_) out->insert(tile.get());
}

std::size_t OccupancyGrid::shared_tile_count() const {
  std::size_t n = 0;
  for (const auto& [index, tile] : tiles_) n += tile.use_count() > 1;
  return n;
}

bool OccupancyGrid::UpdateCell(const CellIndex& cell, float delta) {
  const TileIndex ti = TileOf(cell);
  // The cached tile inline: a ray's cells mostly share one.
  Tile* tile = cached_tile_ != nullptr && ti == cached_index_ ? cached_tile_
                                                              : MutableTile(ti);
  if (tile == nullptr) return false;
  const int64_t n = options_.tile_cells;
  const std::size_t i = static_cast<std::size_t>(
      tile_shift_ >= 0
          ? ((cell.y & (n - 1)) << tile_shift_) + (cell.x & (n - 1))
          : (cell.y - ti.y * n) * n + (cell.x - ti.x * n));
  tile->log_odds[i] =
      std::clamp(tile->log_odds[i] + delta, min_log_odds_, max_log_odds_);
  tile->observed[i] = 1;
  return true;
}

std::vector<OccupancyGrid::SensorPoint> OccupancyGrid::SensorEndPoints(
    const LaserScan& scan) {
  std::vector<SensorPoint> points(scan.ranges_m.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const float r = scan.ranges_m[i];
    if (!scan.IsValidReturn(r)) continue;
    const double a = scan.AngleOf(i);
    points[i] = {r * std::cos(a), r * std::sin(a), r, true};
  }
  return points;
}

double OccupancyGrid::GrazingTailM(const std::vector<SensorPoint>& points,
                                   std::size_t b) const {
  if (!options_.keep_grazing_walls || !points[b].valid) return 0;
  // The surface at beam b from its neighbours' end points.
  const SensorPoint& at = points[b];
  const SensorPoint& p0 = b > 0 && points[b - 1].valid ? points[b - 1] : at;
  const SensorPoint& p1 =
      b + 1 < points.size() && points[b + 1].valid ? points[b + 1] : at;
  const double tx = p1.x - p0.x, ty = p1.y - p0.y;
  const double t = std::hypot(tx, ty);
  const double r = std::hypot(at.x, at.y);
  if (t == 0) return 0;  // No neighbour to tell the surface by.
  // sin of the angle between the beam and the surface.
  const double sin_incidence = std::abs(at.x * ty - at.y * tx) / (r * t);
  const double cos_incidence =
      std::sqrt(std::max(0.0, 1 - sin_incidence * sin_incidence));
  // A ray meeting a wall at angle q runs within one cell of it for the last
  // resolution / tan(q) of its length. At a depth jump the "surface" joins
  // two and runs along the beam; the cap keeps such a beam clearing all but
  // its end.
  return std::min(
      {r, kMaxGrazingTailM,
       options_.resolution_m * cos_incidence / std::max(sin_incidence, 1e-3)});
}

int64_t OccupancyGrid::InsertScan(const Pose2D& sensor_pose_in_map,
                                  const LaserScan& scan) {
  int64_t dropped = 0;
  const CellIndex origin =
      CellOf(sensor_pose_in_map.x_m, sensor_pose_in_map.y_m);
  // Each beam's end point once: the grazing test reads its neighbours' too.
  const std::vector<SensorPoint> points = SensorEndPoints(scan);
  for (std::size_t b = 0; b < points.size(); ++b) {
    if (!points[b].valid || points[b].range_m > options_.max_insert_range_m)
      continue;
    const double r = points[b].range_m;
    double ex, ey;
    sensor_pose_in_map.Transform(points[b].x, points[b].y, &ex, &ey);
    const CellIndex end = CellOf(ex, ey);
    // Bresenham from the sensor cell to the end cell; the end cell is a hit.
    int64_t x = origin.x, y = origin.y;
    const int64_t dx = std::llabs(end.x - x), dy = -std::llabs(end.y - y);
    const int64_t sx = x < end.x ? 1 : -1, sy = y < end.y ? 1 : -1;
    int64_t err = dx + dy;
    // A grazing ray crosses the cells beside the wall it hits just before
    // its end: marking them free would erase the wall that other beams saw
    // there, and the far walls of a corridor would come out as dashes.
    const int64_t steps = std::max(dx, -dy);
    const double tail_m = GrazingTailM(points, b);
    const int64_t free_steps =
        tail_m <= 0 ? steps
                    : static_cast<int64_t>(static_cast<double>(steps) *
                                           std::max(0.0, 1.0 - tail_m / r));
    for (int64_t step = 0; !(x == end.x && y == end.y); ++step) {
      if (step < free_steps && !UpdateCell({x, y}, miss_log_odds_)) ++dropped;
      const int64_t e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y += sy;
      }
    }
    if (!UpdateCell(end, hit_log_odds_)) ++dropped;
  }
  return dropped;
}

std::optional<double> OccupancyGrid::ProbabilityAt(double x_m,
                                                   double y_m) const {
  const CellIndex cell = CellOf(x_m, y_m);
  const TileIndex ti = TileOf(cell);
  const Tile* tile = FindTile(ti);
  if (tile == nullptr) return std::nullopt;
  const std::size_t i = static_cast<std::size_t>(
      (cell.y - ti.y * options_.tile_cells) * options_.tile_cells +
      (cell.x - ti.x * options_.tile_cells));
  if (!tile->observed[i]) return std::nullopt;
  return 1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(tile->log_odds[i])));
}

std::vector<uint8_t> OccupancyGrid::TileBytes(const TileIndex& tile) const {
  const std::size_t n =
      static_cast<std::size_t>(options_.tile_cells) * options_.tile_cells;
  std::vector<uint8_t> out(n, kUnknownByte);
  const Tile* t = FindTile(tile);
  if (t == nullptr) return out;
  for (std::size_t i = 0; i < n; ++i) {
    if (!t->observed[i]) continue;
    const double p =
        1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(t->log_odds[i])));
    out[i] = static_cast<uint8_t>(std::lround(p * 100.0));
  }
  return out;
}

std::vector<TileIndex> OccupancyGrid::TakeDirtyTiles() {
  std::vector<TileIndex> out(dirty_.begin(), dirty_.end());
  dirty_.clear();
  // The next write to the cached tile must mark it again.
  cached_tile_ = nullptr;
  cached_index_ = {INT64_MIN, INT64_MIN};
  std::sort(out.begin(), out.end());
  return out;
}

std::optional<OccupancyGrid::TileBox> OccupancyGrid::TileBounds() const {
  if (tiles_.empty()) return std::nullopt;
  TileBox box{tiles_.begin()->first, tiles_.begin()->first};
  for (const auto& [t, tile] : tiles_) {
    box.min.x = std::min(box.min.x, t.x);
    box.min.y = std::min(box.min.y, t.y);
    box.max.x = std::max(box.max.x, t.x);
    box.max.y = std::max(box.max.y, t.y);
  }
  return box;
}

std::vector<TileIndex> OccupancyGrid::TilesChangedSince(
    const OccupancyGrid& earlier) const {
  std::vector<TileIndex> out;
  for (const auto& [index, tile] : tiles_) {
    auto it = earlier.tiles_.find(index);
    if (it == earlier.tiles_.end() || it->second != tile) out.push_back(index);
  }
  for (const auto& [index, tile] : earlier.tiles_) {
    if (!tiles_.contains(index)) out.push_back(index);
  }
  std::sort(out.begin(), out.end());
  return out;
}

OccupancyGrid OccupancyGrid::CopyOfTiles(
    const std::vector<TileIndex>& tiles) const {
  OccupancyGrid out(options_);
  for (const TileIndex& index : tiles) {
    if (const Tile* t = FindTile(index))
      out.tiles_.emplace(index, std::make_shared<Tile>(*t));
  }
  return out;
}

bool OccupancyGrid::ApplyPatch(OccupancyGrid&& patch,
                               const std::vector<TileIndex>& removed) {
  if (patch.options_.tile_cells != options_.tile_cells) return false;
  cached_tile_ = nullptr;  // It may be one of those replaced or dropped.
  cached_index_ = {INT64_MIN, INT64_MIN};
  for (const TileIndex& index : removed) {
    tiles_.erase(index);
    dirty_.insert(index);
  }
  for (auto& [index, tile] : patch.tiles_) {
    tiles_[index] = std::move(tile);
    dirty_.insert(index);
  }
  patch.tiles_.clear();
  return true;
}

bool OccupancyGrid::SetTileToSum(
    const TileIndex& index, const std::vector<const OccupancyGrid*>& sources) {
  std::vector<const Tile*> parts;
  for (const OccupancyGrid* g : sources) {
    if (g->options_.tile_cells != options_.tile_cells) return false;
    if (const Tile* t = g->FindTile(index)) parts.push_back(t);
  }
  cached_tile_ = nullptr;
  cached_index_ = {INT64_MIN, INT64_MIN};
  if (parts.empty()) {
    tiles_.erase(index);
    dirty_.insert(index);
    return true;
  }
  if (!tiles_.contains(index) &&
      static_cast<int>(tiles_.size()) >= options_.max_tiles) {
    return false;
  }
  const std::size_t n =
      static_cast<std::size_t>(options_.tile_cells) * options_.tile_cells;
  auto sum = std::make_shared<Tile>(
      Tile{std::vector<float>(n, 0.0f), std::vector<uint8_t>(n, 0)});
  for (const Tile* t : parts) {
    for (std::size_t i = 0; i < n; ++i) {
      sum->log_odds[i] += t->log_odds[i];
      sum->observed[i] |= t->observed[i];
    }
  }
  for (float& l : sum->log_odds)
    l = std::clamp(l, min_log_odds_, max_log_odds_);
  tiles_[index] = std::move(sum);
  dirty_.insert(index);
  return true;
}

std::vector<TileIndex> OccupancyGrid::AllTiles() const {
  std::vector<TileIndex> out;
  out.reserve(tiles_.size());
  for (const auto& [k, v] : tiles_) out.push_back(k);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace canary::mapping
