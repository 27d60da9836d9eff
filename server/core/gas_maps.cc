#include "server/core/gas_maps.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace canary::server {

GasMaps::GasMaps(GasMapsOptions options) : options_(std::move(options)) {}

void GasMaps::Entry::Extend(double x_m, double y_m) {
  if (map.size() == 1) {
    min_x_m = max_x_m = x_m;
    min_y_m = max_y_m = y_m;
    return;
  }
  min_x_m = std::min(min_x_m, x_m);
  max_x_m = std::max(max_x_m, x_m);
  min_y_m = std::min(min_y_m, y_m);
  max_y_m = std::max(max_y_m, y_m);
}

Result<GasReadingRef> GasMaps::Add(const std::string& gas,
                                   const std::string& unit, double x_m,
                                   double y_m, double value, double time_s,
                                   bool flagged) {
  if (!std::isfinite(value) || value < 0) {
    return MakeError("bad_gas_reading",
                     gas + ": a concentration must be finite and >= 0");
  }
  auto it = maps_.find(gas);
  if (it == maps_.end()) {
    if (maps_.size() >= options_.max_gases) {
      return MakeError("too_many_gases",
                       "the station maps at most " +
                           std::to_string(options_.max_gases) + " gases");
    }
    auto map = mapping::KernelDmvMap::Create(options_.kernel);
    if (!map) return Unexpected{map.error()};
    Entry entry(std::move(*map));
    entry.unit = unit;
    entry.number = static_cast<uint32_t>(by_number_.size());
    it = maps_.emplace(gas, std::move(entry)).first;
    by_number_.push_back(&it->second);
  }
  Entry& e = it->second;
  if (unit != e.unit) {
    return MakeError("unit_mismatch",
                     gas + " is mapped in " + e.unit + ", not " + unit);
  }
  if (e.map.size() >= options_.max_readings) {
    return MakeError("gas_map_full", gas + " map holds " +
                                         std::to_string(options_.max_readings) +
                                         " readings already");
  }
  if (auto s = e.map.Add({x_m, y_m, value, time_s}); !s) {
    return Unexpected{s.error()};
  }
  e.Extend(x_m, y_m);
  e.version++;
  if (flagged) e.flagged_readings++;
  e.rendered.reset();
  return GasReadingRef{e.number, static_cast<uint32_t>(e.map.size() - 1)};
}

Result<bool> GasMaps::Move(GasReadingRef ref, double x_m, double y_m,
                           double min_move_m) {
  if (ref.gas >= by_number_.size() ||
      ref.index >= by_number_[ref.gas]->map.size()) {
    return MakeError("bad_argument", "no such gas reading");
  }
  Entry& e = *by_number_[ref.gas];
  const auto& r = e.map.readings()[ref.index];
  if (std::hypot(r.x_m - x_m, r.y_m - y_m) < min_move_m) return false;
  if (auto s = e.map.Move(ref.index, x_m, y_m); !s) {
    return Unexpected{s.error()};
  }
  // The box only grows: a drawing a little larger than needed is harmless.
  e.Extend(x_m, y_m);
  e.version++;
  e.rendered.reset();
  return true;
}

std::vector<GasMapSummary> GasMaps::List() const {
  std::vector<GasMapSummary> out;
  for (const auto& [gas, e] : maps_) {
    if (e.map.empty()) continue;
    out.push_back({gas, e.unit, e.map.size(), e.flagged_readings, e.min_x_m,
                   e.min_y_m, e.max_x_m, e.max_y_m, e.version});
  }
  return out;
}

Result<mapping::GasAvoidance> GasMaps::Avoidance(const std::string& gas,
                                                 double level, double sigmas) {
  std::shared_ptr<const RenderedGasMap> drawn;
  if (auto it = maps_.find(gas); it != maps_.end() && it->second.rendered) {
    drawn = it->second.rendered;  // Current: a reading clears it.
  } else if (auto rendered =
                 Render(gas, std::numeric_limits<double>::quiet_NaN());
             rendered) {
    drawn = std::move(*rendered);
  } else {
    return MakeError("bad_field", "no gas map for '" + gas +
                                      "': " + rendered.error().message);
  }
  mapping::GasAvoidance a;
  a.gas = drawn->raster;
  a.level = level;
  a.sigmas = sigmas;
  return a;
}

Result<std::shared_ptr<const RenderedGasMap>> GasMaps::Render(
    const std::string& gas, double source_min_value) {
  auto it = maps_.find(gas);
  if (it == maps_.end() || it->second.map.empty()) {
    return MakeError("unknown_gas", "no readings of " + gas + " yet");
  }
  Entry& e = it->second;
  const bool same_floor =
      e.rendered_min_value == source_min_value ||
      (std::isnan(e.rendered_min_value) && std::isnan(source_min_value));
  if (e.rendered && same_floor) return e.rendered;
  const double margin = 2 * options_.kernel.kernel_width_m;
  auto raster =
      e.map.Render(e.min_x_m - margin, e.min_y_m - margin, e.max_x_m + margin,
                   e.max_y_m + margin, options_.max_render_cells);
  if (!raster) {
    return MakeError("gas_map_too_large", raster.error().message);
  }
  auto out = std::make_shared<RenderedGasMap>();
  out->gas = gas;
  out->unit = e.unit;
  out->version = e.version;
  out->readings = e.map.size();
  out->flagged_readings = e.flagged_readings;
  mapping::HotSpotOptions spots = options_.hot_spots;
  spots.max_support_distance_m = options_.kernel.kernel_width_m;
  spots.min_separation_m =
      std::max(spots.min_separation_m, 3 * options_.kernel.kernel_width_m);
  if (!std::isnan(source_min_value)) {
    spots.field = mapping::GasField::kMean;
    spots.min_value = source_min_value;
    out->mean_sources =
        mapping::FindHotSpots(*raster, spots, &e.map.readings());
    // The variance peaks beside the mean's: on a plume's flanks, often
    // nearer the source (the paper). Each must stand where the mean is
    // above the floor too.
    spots.field = mapping::GasField::kVariance;
    spots.min_value = -std::numeric_limits<double>::infinity();
    for (const auto& p :
         mapping::FindHotSpots(*raster, spots, &e.map.readings())) {
      const int64_t k = raster->CellIndex(p.x_m, p.y_m);
      if (k >= 0 &&
          raster->mean[static_cast<std::size_t>(k)] >= source_min_value) {
        out->variance_sources.push_back(p);
      }
    }
  }
  out->raster = std::move(*raster);
  e.rendered = out;
  e.rendered_min_value = source_min_value;
  return std::shared_ptr<const RenderedGasMap>(out);
}

}  // namespace canary::server
