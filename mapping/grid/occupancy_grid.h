// A 2D occupancy grid in the site frame, stored as log-odds in square tiles
// that are allocated on first touch, so the map grows with the explored area.
// Tiles also carry a dirty flag so a dashboard receives only what changed.
#ifndef CANARY_MAPPING_GRID_OCCUPANCY_GRID_H_
#define CANARY_MAPPING_GRID_OCCUPANCY_GRID_H_

#include <climits>
#include <cstdint>
#include <functional>
#include <optional>
#include <unordered_map>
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
  // Copies drop the tile cache (it points into the source's tiles).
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

  // Tiles changed since the last call, then forgets them.
  std::vector<TileIndex> TakeDirtyTiles();
  std::vector<TileIndex> AllTiles() const;

  const OccupancyGridOptions& options() const { return options_; }
  std::size_t tile_count() const { return tiles_.size(); }

 private:
  struct Tile {
    std::vector<float> log_odds;
    std::vector<uint8_t> observed;
    bool dirty = false;
  };
  // Returns nullptr when the tile budget is spent.
  Tile* MutableTile(const TileIndex& index);
  bool UpdateCell(const CellIndex& cell, float delta);

  OccupancyGridOptions options_;
  float hit_log_odds_, miss_log_odds_, min_log_odds_, max_log_odds_;
  std::unordered_map<TileIndex, Tile, TileIndexHash> tiles_;
  std::vector<TileIndex> dirty_;
  // Consecutive cells of a ray mostly share a tile: skip the hash lookup.
  TileIndex cached_index_{INT64_MIN, INT64_MIN};
  Tile* cached_tile_ = nullptr;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GRID_OCCUPANCY_GRID_H_
