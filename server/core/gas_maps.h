// The station's gas distribution maps: one Kernel DM+V map per gas over
// the whole site, fed by every robot's readings at their SLAM positions,
// drawn on request (and cached until the next reading) with the suspected
// sources. Lives on the pipeline thread; not thread-safe.
#ifndef CANARY_SERVER_CORE_GAS_MAPS_H_
#define CANARY_SERVER_CORE_GAS_MAPS_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/result.h"
#include "mapping/gas/kernel_dmv.h"
#include "mapping/planning/path_planner.h"
#include "server/core/mission.h"

namespace canary::server {

struct GasMapsOptions {
  // 1 m: the width the simulated missions localise their sources with
  // (docs/BENCHMARKS.md, Gas distribution maps); 0.25 m cells.
  mapping::KernelDmvOptions kernel = [] {
    mapping::KernelDmvOptions o;
    o.kernel_width_m = 1.0;
    o.cell_size_m = 0.25;
    return o;
  }();
  std::size_t max_gases = 16;
  // Per gas; beyond it new readings are refused (counted by the caller):
  // about 12 days of one sensor at 2 Hz.
  std::size_t max_readings = 2'000'000;
  // A drawing larger than this is refused (a reading far off the site).
  std::size_t max_render_cells = 4'000'000;
  mapping::HotSpotOptions hot_spots;
};

struct GasMapSummary {
  std::string gas, unit;
  std::size_t readings = 0;
  // Of them, from a sensor flagged at the time (overdue, failed bump...):
  // mapped as any other, and said so beside the map.
  std::size_t flagged_readings = 0;
  double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;  // Readings.
  uint64_t version = 0;  // Rises with every reading.
};

struct RenderedGasMap {
  std::string gas, unit;
  uint64_t version = 0;
  mapping::GasMapRaster raster;
  std::vector<mapping::GasHotSpot> mean_sources, variance_sources;
  std::size_t readings = 0, flagged_readings = 0;
};

// Which reading of which gas map: for moving it when SLAM corrects the past.
struct GasReadingRef {
  uint32_t gas = 0;    // The map's number, in the order gases first came.
  uint32_t index = 0;  // The reading's, in that map.
};

class GasMaps {
 public:
  explicit GasMaps(GasMapsOptions options = {});
  // by_number_ points into maps_: no copies.
  GasMaps(const GasMaps&) = delete;
  GasMaps& operator=(const GasMaps&) = delete;
  GasMaps(GasMaps&&) = default;
  GasMaps& operator=(GasMaps&&) = default;

  // A reading of 'gas' in 'unit' at site (x_m, y_m). The first reading of
  // a gas fixes its map's unit: a later one in another unit fails
  // ("unit_mismatch"; convert before). Also fails on a non-finite or
  // negative value, a position outside the map, too many gases or
  // readings. Cost: one kernel, O((4 sigma / cell)^2). Returns where the
  // reading went, for Move. 'flagged': its sensor was flagged (counted).
  Result<GasReadingRef> Add(const std::string& gas, const std::string& unit,
                            double x_m, double y_m, double value, double time_s,
                            bool flagged = false);
  // Moves a reading to where SLAM now puts it; false (and nothing done)
  // when it is within min_move_m of that already. Fails on an unknown
  // reference or a position the map refuses. Cost: two kernels.
  Result<bool> Move(GasReadingRef ref, double x_m, double y_m,
                    double min_move_m);

  std::vector<GasMapSummary> List() const;

  // The map of 'gas' over its readings' bounding box grown by two kernel
  // widths, with its suspected sources: peaks of the mean (and of the
  // variance) at or above 'source_min_value' in the map's unit (none when
  // it is NaN: oxygen, whose hazard is a low value). The same object until
  // the next reading of that gas. Errors "unknown_gas" and
  // "gas_map_too_large".
  Result<std::shared_ptr<const RenderedGasMap>> Render(const std::string& gas,
                                                       double source_min_value);

  // The map of 'gas' for a planner to keep out of where its mean is above
  // 'level' (the map's unit), widened by 'sigmas' standard deviations
  // (mapping/planning/path_planner.h). The newest drawing, whatever floor
  // its sources were found for; drawn now (no sources) when there is none.
  // Error "bad_field" (as the mission API reports it) when there is no such
  // map or it cannot be drawn.
  Result<mapping::GasAvoidance> Avoidance(const std::string& gas, double level,
                                          double sigmas);
  // As a mission asks for it: its sigmas, or 'default_sigmas' unset.
  Result<mapping::GasAvoidance> Avoidance(const GasAvoidanceRequest& request,
                                          double default_sigmas) {
    return Avoidance(request.gas, request.above,
                     request.sigmas.value_or(default_sigmas));
  }

  const GasMapsOptions& options() const { return options_; }

 private:
  struct Entry {
    explicit Entry(mapping::KernelDmvMap m) : map(std::move(m)) {}
    mapping::KernelDmvMap map;
    std::string unit;
    uint64_t version = 0;
    std::size_t flagged_readings = 0;
    double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;
    std::shared_ptr<const RenderedGasMap> rendered;
    double rendered_min_value = 0;
    uint32_t number = 0;
    void Extend(double x_m, double y_m);
  };
  GasMapsOptions options_;
  std::map<std::string, Entry> maps_;
  std::vector<Entry*> by_number_;  // Entries never move in a std::map.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_GAS_MAPS_H_
