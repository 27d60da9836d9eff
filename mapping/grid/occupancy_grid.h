// A 2D occupancy grid in the site frame, stored as log-odds in square tiles
// that are allocated on first touch, so the map grows with the explored area.
// Changed tiles are remembered so a dashboard receives only what changed.
// Copies share their tiles until one side writes (copy on write): a particle
// filter's particles each hold a grid, and most of their tiles are the same.
#ifndef CANARY_MAPPING_GRID_OCCUPANCY_GRID_H_
#define CANARY_MAPPING_GRID_OCCUPANCY_GRID_H_

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping {

struct OccupancyGridOptions {
  double resolution_m = 0.05;  // Cell edge length.
  int tile_cells =
      64;  // Tile edge in cells (tiles are what dashboards receive).
  double hit_probability = 0.70;   // Inverse sensor model at a beam end point.
  double miss_probability = 0.40;  // Inverse sensor model along a beam.
  double min_probability = 0.12;   // Clamp, so a cell can change its mind.
  double max_probability = 0.97;
  double max_insert_range_m = 30.0;  // Returns beyond this are ignored.
  // A ray that meets a wall at a grazing angle marks nothing free in its
  // last resolution / tan(angle) (where it runs beside the wall), the angle
  // estimated from the neighbouring beams' end points.
  bool keep_grazing_walls = true;
  int max_tiles =
      4096;  // Memory bound (4096 tiles × 4096 cells × 5 B ≈ 84 MB).
};

struct CellIndex {
  int64_t x = 0;
  int64_t y = 0;
  bool operator==(const CellIndex&) const = default;
};

struct TileIndex {
  int64_t x = 0;
  int64_t y = 0;
  bool operator==(const TileIndex&) const = default;
  bool operator<(const TileIndex& o) const {
    return x != o.x ? x < o.x : y < o.y;
  }
};

struct TileIndexHash {
  std::size_t operator()(const TileIndex& t) const {
    return std::hash<int64_t>()(t.x * 73856093) ^
           std::hash<int64_t>()(t.y * 19349663);
  }
};

class OccupancyGrid {
 public:
  // Value of an unobserved cell in TileBytes().
  static constexpr uint8_t kUnknownByte = 255;

  explicit OccupancyGrid(const OccupancyGridOptions& options);
  // O(tiles): the tiles are shared, not copied. Not thread-safe against
  // writes to 'other' (it drops other's tile cache).
  OccupancyGrid(const OccupancyGrid& other);
  OccupancyGrid& operator=(const OccupancyGrid& other);
  OccupancyGrid(OccupancyGrid&&) noexcept = default;
  OccupancyGrid& operator=(OccupancyGrid&&) noexcept = default;

  // Integrates 'scan' taken from 'sensor_pose_in_map' (site frame): cells along
  // each valid beam become more likely free, the end cell more likely occupied.
  // Rays without a return are skipped. Cost: O(beams × range/resolution).
  // Returns the number of cells dropped because the tile budget was spent.
  int64_t InsertScan(const Pose2D& sensor_pose_in_map, const LaserScan& scan);

  // Occupancy probability of the cell containing (x_m, y_m), or nullopt when
  // that cell was never observed.
  std::optional<double> ProbabilityAt(double x_m, double y_m) const;

  CellIndex CellOf(double x_m, double y_m) const;
  TileIndex TileOf(const CellIndex& cell) const;

  // T×T bytes, row-major, row 0 = lowest y: occupancy in percent (0..100) or
  // kUnknownByte. An unallocated tile gives all kUnknownByte.
  std::vector<uint8_t> TileBytes(const TileIndex& tile) const;

  // Calls f(cell) for every observed cell with min <= cell <= max (both
  // coordinates) whose occupancy probability is above 'probability'.
  // Cost: O(allocated cells in the box); unallocated tiles are skipped.
  template <class F>
  void ForEachOccupied(const CellIndex& min, const CellIndex& max,
                       double probability, F&& f) const;

  // Tiles changed since the last call, then forgets them.
  std::vector<TileIndex> TakeDirtyTiles();
  std::vector<TileIndex> AllTiles() const;
  // The smallest box of tiles holding every allocated one (inclusive
  // corners); none while no tile is. O(tiles).
  struct TileBox {
    TileIndex min, max;
    int64_t width_tiles() const { return max.x - min.x + 1; }
    int64_t height_tiles() const { return max.y - min.y + 1; }
  };
  std::optional<TileBox> TileBounds() const;

  // Handing a map to another thread in pieces (the station's SLAM worker to
  // its pipeline). Tiles of this grid or of 'earlier' that may differ
  // between the two: in one only, or not the same shared tile. 'earlier' is
  // a copy of this grid taken before, so unchanged tiles are still shared
  // and a written one was copied on write. Same thread only. O(tiles).
  std::vector<TileIndex> TilesChangedSince(const OccupancyGrid& earlier) const;
  // A grid with deep copies of those of 'tiles' this grid has (the rest are
  // left out). It shares nothing with this one, so it may be moved to
  // another thread. Cost: O(tiles x cells).
  OccupancyGrid CopyOfTiles(const std::vector<TileIndex>& tiles) const;
  // Takes each tile of 'patch' in place of its own and drops the tiles in
  // 'removed'; both become dirty (a dropped tile reads unknown). False, and
  // nothing changed, when the tile sizes differ.
  bool ApplyPatch(OccupancyGrid&& patch, const std::vector<TileIndex>& removed);
  // Tile 'index' becomes the sum of that tile's log-odds in 'sources'
  // (clamped to this grid's limits; observed where any source observed), or
  // is dropped when no source has it. Marks it dirty. Merges robots' maps of
  // one site. False when the tile budget is spent or a source's tile size
  // differs. Cost: O(sources x cells).
  bool SetTileToSum(const TileIndex& index,
                    const std::vector<const OccupancyGrid*>& sources);

  const OccupancyGridOptions& options() const { return options_; }
  std::size_t tile_count() const { return tiles_.size(); }
  // Tiles this grid shares with a copy (or a copy's copy).
  std::size_t shared_tile_count() const;
  // Adds the identity of each of its tiles to 'out' (to count the distinct
  // tiles of many grids that share some).
  void CollectTiles(std::unordered_set<const void*>* out) const;

 private:
  struct Tile {
    std::vector<float> log_odds;
    std::vector<uint8_t> observed;
  };
  // A tile this grid alone owns (copied first if shared), or nullptr when
  // the tile budget is spent.
  Tile* MutableTile(const TileIndex& index);
  const Tile* FindTile(const TileIndex& index) const;
  bool UpdateCell(const CellIndex& cell, float delta);
  // A beam's end point in the sensor frame; valid when it has a return.
  struct SensorPoint {
    double x = 0, y = 0, range_m = 0;
    bool valid = false;
  };
  static std::vector<SensorPoint> SensorEndPoints(const LaserScan& scan);
  // How much of beam b's end runs beside the surface it hits (metres; 0
  // when not estimated): see keep_grazing_walls.
  double GrazingTailM(const std::vector<SensorPoint>& points,
                      std::size_t b) const;
  // The most of a beam's end left unmarked (a 3 degree graze on 5 cm cells).
  static constexpr double kMaxGrazingTailM = 1.0;

  OccupancyGridOptions options_;
  // log2(tile_cells) when that is a power of two (the default 64), else -1:
  // a ray's cells then find their tile by shifts, not four divisions.
  int tile_shift_ = -1;
  float hit_log_odds_, miss_log_odds_, min_log_odds_, max_log_odds_;
  std::unordered_map<TileIndex, std::shared_ptr<Tile>, TileIndexHash> tiles_;
  std::unordered_set<TileIndex, TileIndexHash> dirty_;
  // Consecutive cells of a ray mostly share a tile: skip the hash lookup.
  // Only ever a tile this grid owns alone; a copy resets it on both sides.
  mutable TileIndex cached_index_{INT64_MIN, INT64_MIN};
  mutable Tile* cached_tile_ = nullptr;
};

template <class F>
void OccupancyGrid::ForEachOccupied(const CellIndex& min, const CellIndex& max,
                                    double probability, F&& f) const {
  const float threshold =
      static_cast<float>(std::log(probability / (1.0 - probability)));
  const int64_t n = options_.tile_cells;
  const TileIndex t0 = TileOf(min), t1 = TileOf(max);
  for (int64_t ty = t0.y; ty <= t1.y; ++ty) {
    for (int64_t tx = t0.x; tx <= t1.x; ++tx) {
      const Tile* tile = FindTile({tx, ty});
      if (tile == nullptr) continue;
      const int64_t x0 = std::max(min.x - tx * n, int64_t{0});
      const int64_t x1 = std::min(max.x - tx * n, n - 1);
      const int64_t y0 = std::max(min.y - ty * n, int64_t{0});
      const int64_t y1 = std::min(max.y - ty * n, n - 1);
      for (int64_t ly = y0; ly <= y1; ++ly) {
        for (int64_t lx = x0; lx <= x1; ++lx) {
          const std::size_t i = static_cast<std::size_t>(ly * n + lx);
          // An unobserved cell holds 0, under any threshold above even.
          if (tile->log_odds[i] > threshold &&
              (threshold > 0 || tile->observed[i]))
            f(CellIndex{tx * n + lx, ty * n + ly});
        }
      }
    }
  }
}

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GRID_OCCUPANCY_GRID_H_
