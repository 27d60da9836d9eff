#include "mapping/gas/kernel_dmv_3d.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "mapping/gas/kernel_dmv_detail.h"

namespace canary::mapping {
namespace {

using kernel_dmv_detail::Confidence;
using kernel_dmv_detail::FloorToCell;
using kernel_dmv_detail::kMaxAbsValue;
using kernel_dmv_detail::kPi;
using kernel_dmv_detail::MeanFromSums;

// Block (ix, iy, iz >> bits) packed in 64 bits, 21 bits per axis; the
// shifts floor, so negative voxels land in negative blocks.
uint64_t BlockKey(int64_t ix, int64_t iy, int64_t iz, int bits) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  return ((static_cast<uint64_t>(ix >> bits) & kMask) << 42) |
         ((static_cast<uint64_t>(iy >> bits) & kMask) << 21) |
         (static_cast<uint64_t>(iz >> bits) & kMask);
}

}  // namespace

int64_t GasVoxelRaster::CellIndex(double x_m, double y_m, double z_m) const {
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || !std::isfinite(z_m) ||
      cell_size_m <= 0)
    return -1;
  const double ix = std::floor((x_m - origin_x_m) / cell_size_m);
  const double iy = std::floor((y_m - origin_y_m) / cell_size_m);
  const double iz = std::floor((z_m - origin_z_m) / cell_size_m);
  if (ix < 0 || iy < 0 || iz < 0 || ix >= nx || iy >= ny || iz >= nz) return -1;
  return (static_cast<int64_t>(iz) * ny + static_cast<int64_t>(iy)) * nx +
         static_cast<int64_t>(ix);
}

GasMapRaster GasVoxelRaster::Layer(int iz) const {
  GasMapRaster out;
  if (iz < 0 || iz >= nz) return out;
  out.origin_x_m = origin_x_m;
  out.origin_y_m = origin_y_m;
  out.cell_size_m = cell_size_m;
  out.width = nx;
  out.height = ny;
  out.background_mean = background_mean;
  out.background_variance = background_variance;
  const auto first = static_cast<std::ptrdiff_t>(iz) * nx * ny;
  const auto last = first + static_cast<std::ptrdiff_t>(nx) * ny;
  out.mean.assign(mean.begin() + first, mean.begin() + last);
  out.variance.assign(variance.begin() + first, variance.begin() + last);
  out.confidence.assign(confidence.begin() + first, confidence.begin() + last);
  out.weight.assign(weight.begin() + first, weight.begin() + last);
  return out;
}

KernelDmv3dMap::KernelDmv3dMap(const KernelDmv3dOptions& options)
    : options_(options), recency_(options.recency_decay_per_s) {
  sigma_z_m_ = options.vertical_kernel_width_m > 0
                   ? options.vertical_kernel_width_m
                   : options.kernel_width_m;
  const double peak = 1.0 / (std::sqrt(2 * kPi) * options.kernel_width_m);
  confidence_scale_ =
      options.confidence_scale > 0 ? options.confidence_scale : peak;
}

Result<KernelDmv3dMap> KernelDmv3dMap::Create(
    const KernelDmv3dOptions& options) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(options.kernel_width_m) || !positive(options.cell_size_m) ||
      !positive(options.cutoff_widths) ||
      !std::isfinite(options.vertical_kernel_width_m) ||
      options.vertical_kernel_width_m < 0) {
    return MakeError("bad_gas_map_options",
                     "kernel widths, cell size and cutoff must be positive");
  }
  if (!std::isfinite(options.confidence_scale) ||
      options.confidence_scale < 0 ||
      !std::isfinite(options.recency_decay_per_s) ||
      options.recency_decay_per_s < 0) {
    return MakeError("bad_gas_map_options",
                     "confidence scale and recency decay must be >= 0");
  }
  if (!positive(options.max_abs_coordinate_m) ||
      options.max_abs_coordinate_m / options.cell_size_m > 1e5 * 16) {
    // Block indices must fit 21 bits each.
    return MakeError("bad_gas_map_options",
                     "max_abs_coordinate_m must be positive and within 1.6 "
                     "million voxels of the origin");
  }
  const double sz = options.vertical_kernel_width_m > 0
                        ? options.vertical_kernel_width_m
                        : options.kernel_width_m;
  const double across =
      2 * options.cutoff_widths * options.kernel_width_m / options.cell_size_m;
  const double up = 2 * options.cutoff_widths * sz / options.cell_size_m;
  if (across * across * up > 4e6) {
    return MakeError("bad_gas_map_options",
                     "kernels would touch more than four million voxels per "
                     "reading");
  }
  return KernelDmv3dMap(options);
}

void KernelDmv3dMap::AxisFactors(double centre_m, double sigma_m, int64_t first,
                                 int64_t count, std::vector<double>* u2,
                                 std::vector<double>* factor) const {
  const double c = options_.cell_size_m;
  u2->resize(static_cast<std::size_t>(count));
  factor->resize(static_cast<std::size_t>(count));
  for (int64_t i = 0; i < count; ++i) {
    const double u = ((first + i + 0.5) * c - centre_m) / sigma_m;
    (*u2)[static_cast<std::size_t>(i)] = u * u;
    (*factor)[static_cast<std::size_t>(i)] = std::exp(-0.5 * u * u);
  }
}

void KernelDmv3dMap::KernelRange(double v_m, double reach_m, int64_t* first,
                                 int64_t* last) const {
  *first = FloorToCell(v_m - reach_m, options_.cell_size_m);
  *last = FloorToCell(v_m + reach_m, options_.cell_size_m);
}

void KernelDmv3dMap::Rescale(double f) {
  for (auto& [key, block] : blocks_) {
    for (double& w : block.weight) w *= f;
    for (double& w : block.weighted) w *= f;
  }
  total_scale_ *= f;
  total_scaled_value_ *= f;
}

Status KernelDmv3dMap::Add(const GasReading3d& r) {
  if (!std::isfinite(r.x_m) || !std::isfinite(r.y_m) || !std::isfinite(r.z_m) ||
      !std::isfinite(r.value) || !std::isfinite(r.time_s)) {
    return MakeError("bad_gas_reading", "non-finite position, value or time");
  }
  const double limit = options_.max_abs_coordinate_m;
  if (std::abs(r.x_m) > limit || std::abs(r.y_m) > limit ||
      std::abs(r.z_m) > limit) {
    return MakeError("position_outside_map",
                     "reading at (" + std::to_string(r.x_m) + ", " +
                         std::to_string(r.y_m) + ", " + std::to_string(r.z_m) +
                         ") m is beyond the map's " + std::to_string(limit) +
                         " m from the site origin");
  }
  if (std::abs(r.value) > kMaxAbsValue) {
    return MakeError("bad_gas_reading", "value out of range");
  }
  if (const double f = recency_.Observe(r.time_s, readings_.empty()); f != 1) {
    Rescale(f);
  }
  const double scale = recency_.StoredScale(r.time_s);
  const double s = options_.kernel_width_m;
  const double cut = options_.cutoff_widths;
  int64_t ix0, ix1, iy0, iy1, iz0, iz1;
  KernelRange(r.x_m, cut * s, &ix0, &ix1);
  KernelRange(r.y_m, cut * s, &iy0, &iy1);
  KernelRange(r.z_m, cut * sigma_z_m_, &iz0, &iz1);
  AxisFactors(r.x_m, s, ix0, ix1 - ix0 + 1, &ux2_, &fx_);
  AxisFactors(r.y_m, s, iy0, iy1 - iy0 + 1, &uy2_, &fy_);
  AxisFactors(r.z_m, sigma_z_m_, iz0, iz1 - iz0 + 1, &uz2_, &fz_);
  const double cut2 = cut * cut;
  const double peak = scale / (std::sqrt(2 * kPi) * s);
  constexpr int64_t kMask = kBlockCells - 1;
  for (int64_t iz = iz0; iz <= iz1; ++iz) {
    const std::size_t k = static_cast<std::size_t>(iz - iz0);
    const double wz = peak * fz_[k];
    for (int64_t iy = iy0; iy <= iy1; ++iy) {
      const std::size_t j = static_cast<std::size_t>(iy - iy0);
      const double uyz = uy2_[j] + uz2_[k];
      if (uyz > cut2) continue;
      const double wyz = wz * fy_[j];
      Block* block = nullptr;
      int64_t block_x = 0;
      for (int64_t ix = ix0; ix <= ix1; ++ix) {
        const std::size_t i = static_cast<std::size_t>(ix - ix0);
        if (ux2_[i] + uyz > cut2) continue;
        if (block == nullptr || (ix >> kBlockBits) != block_x) {
          block = &blocks_[BlockKey(ix, iy, iz, kBlockBits)];
          block_x = ix >> kBlockBits;
        }
        const auto cell = static_cast<std::size_t>(
            ((iz & kMask) * kBlockCells + (iy & kMask)) * kBlockCells +
            (ix & kMask));
        const double w = wyz * fx_[i];
        block->weight[cell] += w;
        block->weighted[cell] += w * r.value;
      }
    }
  }
  total_scale_ += scale;
  total_scaled_value_ += scale * r.value;
  readings_.push_back(r);
  return OkStatus();
}

void KernelDmv3dMap::CellSums(int64_t ix, int64_t iy, int64_t iz,
                              double* weight, double* weighted) const {
  const auto it = blocks_.find(BlockKey(ix, iy, iz, kBlockBits));
  if (it == blocks_.end()) {
    *weight = *weighted = 0;
    return;
  }
  constexpr int64_t kMask = kBlockCells - 1;
  const auto cell = static_cast<std::size_t>(
      ((iz & kMask) * kBlockCells + (iy & kMask)) * kBlockCells + (ix & kMask));
  const double s = recency_.ToNewest();
  *weight = it->second.weight[cell] * s;
  *weighted = it->second.weighted[cell] * s;
}

double KernelDmv3dMap::BackgroundMean() const {
  return total_scale_ > 0 ? total_scaled_value_ / total_scale_ : 0;
}

double KernelDmv3dMap::MeanAt(double x_m, double y_m, double z_m) const {
  const double c = options_.cell_size_m;
  double w, wr;
  CellSums(FloorToCell(x_m, c), FloorToCell(y_m, c), FloorToCell(z_m, c), &w,
           &wr);
  return MeanFromSums(w, wr, BackgroundMean(), confidence_scale_);
}

Result<GasVoxelRaster> KernelDmv3dMap::Render(double min_x_m, double min_y_m,
                                              double min_z_m, double max_x_m,
                                              double max_y_m, double max_z_m,
                                              std::size_t max_cells) const {
  const double lo[3] = {min_x_m, min_y_m, min_z_m};
  const double hi[3] = {max_x_m, max_y_m, max_z_m};
  return RenderBox(lo, hi, max_cells, nullptr, std::nullopt);
}

Result<GasVoxelRaster> KernelDmv3dMap::RenderBox(
    const double lo_m[3], const double hi_m[3], std::size_t max_cells,
    const std::vector<std::size_t>* only,
    std::optional<double> background_variance) const {
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(lo_m[a]) || !std::isfinite(hi_m[a])) {
      return MakeError("bad_gas_map_window", "non-finite box");
    }
    if (hi_m[a] < lo_m[a]) {
      return MakeError("bad_gas_map_window", "empty box");
    }
  }
  const double c = options_.cell_size_m;
  const int64_t ix0 = FloorToCell(lo_m[0], c), iy0 = FloorToCell(lo_m[1], c),
                iz0 = FloorToCell(lo_m[2], c);
  const int64_t nx = FloorToCell(hi_m[0], c) - ix0 + 1;
  const int64_t ny = FloorToCell(hi_m[1], c) - iy0 + 1;
  const int64_t nz = FloorToCell(hi_m[2], c) - iz0 + 1;
  if (static_cast<double>(nx) * static_cast<double>(ny) *
          static_cast<double>(nz) >
      static_cast<double>(max_cells)) {
    return MakeError("gas_map_window_too_large",
                     std::to_string(nx) + " x " + std::to_string(ny) + " x " +
                         std::to_string(nz) + " voxels is more than the " +
                         "limit of " + std::to_string(max_cells));
  }
  GasVoxelRaster out;
  out.origin_x_m = ix0 * c;
  out.origin_y_m = iy0 * c;
  out.origin_z_m = iz0 * c;
  out.cell_size_m = c;
  out.nx = static_cast<int>(nx);
  out.ny = static_cast<int>(ny);
  out.nz = static_cast<int>(nz);
  const auto cells = static_cast<std::size_t>(nx * ny * nz);
  out.mean.assign(cells, 0);
  out.variance.assign(cells, 0);
  out.confidence.assign(cells, 0);
  out.weight.assign(cells, 0);
  const double r0 = BackgroundMean();
  out.background_mean = r0;
  for (int64_t iz = 0; iz < nz; ++iz) {
    for (int64_t iy = 0; iy < ny; ++iy) {
      for (int64_t ix = 0; ix < nx; ++ix) {
        const auto k = static_cast<std::size_t>((iz * ny + iy) * nx + ix);
        double weighted;
        CellSums(ix0 + ix, iy0 + iy, iz0 + iz, &out.weight[k], &weighted);
        out.confidence[k] = Confidence(out.weight[k], confidence_scale_);
        out.mean[k] =
            MeanFromSums(out.weight[k], weighted, r0, confidence_scale_);
      }
    }
  }

  // Second pass: each reading's residual against its own voxel's mean.
  const double s = options_.kernel_width_m;
  const double cut = options_.cutoff_widths;
  const double cut2 = cut * cut;
  const double peak = 1.0 / (std::sqrt(2 * kPi) * s);
  std::vector<double> spread(cells, 0);
  std::vector<double> ux2, uy2, uz2, fx, fy, fz;
  double phi_sum = 0, phi_residual2_sum = 0;
  const std::size_t n = only ? only->size() : readings_.size();
  for (std::size_t q = 0; q < n; ++q) {
    const GasReading3d& r = readings_[only ? (*only)[q] : q];
    const double phi = recency_.Phi(r.time_s);
    double w, wr;
    CellSums(FloorToCell(r.x_m, c), FloorToCell(r.y_m, c),
             FloorToCell(r.z_m, c), &w, &wr);
    const double e = r.value - MeanFromSums(w, wr, r0, confidence_scale_);
    const double e2 = e * e;
    phi_sum += phi;
    phi_residual2_sum += phi * e2;
    int64_t a0, a1, b0, b1, h0, h1;
    KernelRange(r.x_m, cut * s, &a0, &a1);
    KernelRange(r.y_m, cut * s, &b0, &b1);
    KernelRange(r.z_m, cut * sigma_z_m_, &h0, &h1);
    a0 = std::max<int64_t>(a0, ix0);
    a1 = std::min<int64_t>(a1, ix0 + nx - 1);
    b0 = std::max<int64_t>(b0, iy0);
    b1 = std::min<int64_t>(b1, iy0 + ny - 1);
    h0 = std::max<int64_t>(h0, iz0);
    h1 = std::min<int64_t>(h1, iz0 + nz - 1);
    if (a0 > a1 || b0 > b1 || h0 > h1) continue;  // Kernel off the box.
    AxisFactors(r.x_m, s, a0, a1 - a0 + 1, &ux2, &fx);
    AxisFactors(r.y_m, s, b0, b1 - b0 + 1, &uy2, &fy);
    AxisFactors(r.z_m, sigma_z_m_, h0, h1 - h0 + 1, &uz2, &fz);
    const double amount = peak * phi * e2;
    for (int64_t iz = h0; iz <= h1; ++iz) {
      const std::size_t k = static_cast<std::size_t>(iz - h0);
      for (int64_t iy = b0; iy <= b1; ++iy) {
        const std::size_t j = static_cast<std::size_t>(iy - b0);
        const double uyz = uy2[j] + uz2[k];
        if (uyz > cut2) continue;
        const double wyz = amount * fz[k] * fy[j];
        double* row = &spread[static_cast<std::size_t>(
            ((iz - iz0) * ny + (iy - iy0)) * nx)];
        for (int64_t ix = a0; ix <= a1; ++ix) {
          const std::size_t i = static_cast<std::size_t>(ix - a0);
          if (ux2[i] + uyz > cut2) continue;
          row[ix - ix0] += wyz * fx[i];
        }
      }
    }
  }
  const double v0 = background_variance
                        ? *background_variance
                        : (phi_sum > 0 ? phi_residual2_sum / phi_sum : 0);
  out.background_variance = v0;
  kernel_dmv_detail::FinishVariance(out.confidence, out.weight, spread, v0,
                                    &out.variance);
  return out;
}

Result<GasVoxelRaster> KernelDmv3dMap::RenderAll(double margin_m,
                                                 std::size_t max_cells) const {
  if (readings_.empty()) {
    return MakeError("empty_gas_map", "the map has no readings");
  }
  if (!std::isfinite(margin_m) || margin_m < 0) {
    return MakeError("bad_gas_map_window", "margin must be >= 0");
  }
  double lo[3] = {readings_[0].x_m, readings_[0].y_m, readings_[0].z_m};
  double hi[3] = {lo[0], lo[1], lo[2]};
  for (const GasReading3d& r : readings_) {
    const double p[3] = {r.x_m, r.y_m, r.z_m};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  return Render(lo[0] - margin_m, lo[1] - margin_m, lo[2] - margin_m,
                hi[0] + margin_m, hi[1] + margin_m, hi[2] + margin_m,
                max_cells);
}

double KernelDmv3dMap::BackgroundVariance() const {
  const double c = options_.cell_size_m;
  const double r0 = BackgroundMean();
  double phi_sum = 0, phi_residual2_sum = 0;
  for (const GasReading3d& r : readings_) {
    const double phi = recency_.Phi(r.time_s);
    double w, wr;
    CellSums(FloorToCell(r.x_m, c), FloorToCell(r.y_m, c),
             FloorToCell(r.z_m, c), &w, &wr);
    const double e = r.value - MeanFromSums(w, wr, r0, confidence_scale_);
    phi_sum += phi;
    phi_residual2_sum += phi * e * e;
  }
  return phi_sum > 0 ? phi_residual2_sum / phi_sum : 0;
}

Result<GasRegionRasters> KernelDmv3dMap::RenderRegions(
    double margin_m, std::size_t max_cells) const {
  if (readings_.empty()) {
    return MakeError("empty_gas_map", "the map has no readings");
  }
  if (!std::isfinite(margin_m) || margin_m < 0) {
    return MakeError("bad_gas_map_window", "margin must be >= 0");
  }
  // Readings in neighbouring cells of this size are one group; readings
  // further apart are more than two kernel reaches (and margins) apart, so
  // no group's kernels touch another group's box.
  const double reach =
      options_.cutoff_widths * std::max(options_.kernel_width_m, sigma_z_m_);
  const double g = std::max(2 * (reach + margin_m), options_.cell_size_m);
  std::unordered_map<uint64_t, std::vector<std::size_t>> cells;
  for (std::size_t i = 0; i < readings_.size(); ++i) {
    const GasReading3d& r = readings_[i];
    cells[BlockKey(FloorToCell(r.x_m, g), FloorToCell(r.y_m, g),
                   FloorToCell(r.z_m, g), 0)]
        .push_back(i);
  }
  // Connected groups of cells (26 neighbours), by flood fill.
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  std::unordered_map<uint64_t, bool> seen;
  std::vector<std::vector<std::size_t>> groups;
  for (const auto& [key, members] : cells) {
    if (seen[key]) continue;
    seen[key] = true;
    std::vector<uint64_t> stack = {key};
    std::vector<std::size_t> group;
    while (!stack.empty()) {
      const uint64_t k = stack.back();
      stack.pop_back();
      const auto& here = cells.at(k);
      group.insert(group.end(), here.begin(), here.end());
      const int64_t kx = static_cast<int64_t>((k >> 42) & kMask);
      const int64_t ky = static_cast<int64_t>((k >> 21) & kMask);
      const int64_t kz = static_cast<int64_t>(k & kMask);
      for (int64_t dz = -1; dz <= 1; ++dz) {
        for (int64_t dy = -1; dy <= 1; ++dy) {
          for (int64_t dx = -1; dx <= 1; ++dx) {
            // The packed fields wrap, as BlockKey's do.
            const uint64_t n =
                ((static_cast<uint64_t>(kx + dx) & kMask) << 42) |
                ((static_cast<uint64_t>(ky + dy) & kMask) << 21) |
                (static_cast<uint64_t>(kz + dz) & kMask);
            if (n == k || !cells.count(n) || seen[n]) continue;
            seen[n] = true;
            stack.push_back(n);
          }
        }
      }
    }
    groups.push_back(std::move(group));
  }
  std::sort(groups.begin(), groups.end(),
            [](const auto& a, const auto& b) { return a.size() > b.size(); });
  GasRegionRasters out;
  const double v0 = BackgroundVariance();
  std::size_t budget = max_cells;
  const double c = options_.cell_size_m;
  for (auto& group : groups) {
    double lo[3] = {readings_[group[0]].x_m, readings_[group[0]].y_m,
                    readings_[group[0]].z_m};
    double hi[3] = {lo[0], lo[1], lo[2]};
    for (std::size_t i : group) {
      const double p[3] = {readings_[i].x_m, readings_[i].y_m,
                           readings_[i].z_m};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], p[a] - margin_m);
        hi[a] = std::max(hi[a], p[a] + margin_m);
      }
    }
    double cells_needed = 1;
    for (int a = 0; a < 3; ++a) {
      cells_needed *= std::floor(hi[a] / c) - std::floor(lo[a] / c) + 1;
    }
    if (cells_needed > static_cast<double>(budget)) {
      out.skipped_regions++;
      out.skipped_readings += group.size();
      continue;
    }
    auto raster = RenderBox(lo, hi, budget, &group, v0);
    if (!raster) return Unexpected{raster.error()};
    budget -= raster->mean.size();
    out.rasters.push_back(std::move(*raster));
  }
  return out;
}

Result<double> PredictiveNlpd3d(const KernelDmv3dMap& map,
                                const std::vector<GasReading3d>& test,
                                double variance_floor) {
  if (test.empty() || map.size() == 0) {
    return MakeError("empty_gas_data", "NLPD needs a map and test readings");
  }
  if (!std::isfinite(variance_floor) || variance_floor <= 0) {
    return MakeError("bad_argument", "variance floor must be positive");
  }
  double lo[3] = {test[0].x_m, test[0].y_m, test[0].z_m};
  double hi[3] = {lo[0], lo[1], lo[2]};
  for (const GasReading3d& r : test) {
    if (!std::isfinite(r.x_m) || !std::isfinite(r.y_m) ||
        !std::isfinite(r.z_m) || !std::isfinite(r.value)) {
      return MakeError("bad_gas_reading", "non-finite test reading");
    }
    const double p[3] = {r.x_m, r.y_m, r.z_m};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  auto raster = map.Render(lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
  if (!raster) return Unexpected{raster.error()};
  double sum = 0;
  for (const GasReading3d& r : test) {
    const int64_t k = raster->CellIndex(r.x_m, r.y_m, r.z_m);
    if (k < 0) continue;  // Cannot happen: the raster covers every point.
    const auto i = static_cast<std::size_t>(k);
    sum += kernel_dmv_detail::NlpdTerm(r.value, raster->mean[i],
                                       raster->variance[i], variance_floor);
  }
  return kernel_dmv_detail::Nlpd(sum, test.size());
}

std::vector<GasHotSpot3d> FindHotSpots3d(
    const GasVoxelRaster& raster, const HotSpotOptions& options,
    const std::vector<GasReading3d>* support) {
  const std::vector<double>& v =
      options.field == GasField::kMean ? raster.mean : raster.variance;
  const double background = options.field == GasField::kMean
                                ? raster.background_mean
                                : raster.background_variance;
  std::vector<GasHotSpot3d> peaks;
  const int nx = raster.nx, ny = raster.ny, nz = raster.nz;
  const std::size_t cells = static_cast<std::size_t>(nx) * ny * nz;
  if (v.size() != cells || raster.confidence.size() != cells) return peaks;
  auto index = [&](int ix, int iy, int iz) {
    return (static_cast<std::size_t>(iz) * ny + iy) * nx + ix;
  };
  // With support: only voxels within reach of a reading take part.
  std::vector<char> inside;
  if (support != nullptr) {
    inside.assign(cells, 0);
    const double reach = options.max_support_distance_m;
    const double c = raster.cell_size_m;
    for (const GasReading3d& r : *support) {
      const double p[3] = {r.x_m, r.y_m, r.z_m};
      const double o[3] = {raster.origin_x_m, raster.origin_y_m,
                           raster.origin_z_m};
      const int n[3] = {nx, ny, nz};
      int lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::max(
            0, static_cast<int>(std::floor((p[a] - reach - o[a]) / c)));
        hi[a] = std::min(
            n[a] - 1, static_cast<int>(std::floor((p[a] + reach - o[a]) / c)));
      }
      for (int iz = lo[2]; iz <= hi[2]; ++iz) {
        for (int iy = lo[1]; iy <= hi[1]; ++iy) {
          for (int ix = lo[0]; ix <= hi[0]; ++ix) {
            const auto centre = raster.CellCentre(ix, iy, iz);
            const double dx = centre[0] - p[0], dy = centre[1] - p[1],
                         dz = centre[2] - p[2];
            if (dx * dx + dy * dy + dz * dz <= reach * reach) {
              inside[index(ix, iy, iz)] = 1;
            }
          }
        }
      }
    }
  }
  auto usable = [&](std::size_t k) { return inside.empty() || inside[k]; };
  for (int iz = 0; iz < nz; ++iz) {
    for (int iy = 0; iy < ny; ++iy) {
      for (int ix = 0; ix < nx; ++ix) {
        const std::size_t k = index(ix, iy, iz);
        if (!usable(k) || raster.confidence[k] < options.min_confidence ||
            !(v[k] > background) || v[k] < options.min_value) {
          continue;
        }
        bool peak = true;
        for (int dz = -1; dz <= 1 && peak; ++dz) {
          for (int dy = -1; dy <= 1 && peak; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              const int x2 = ix + dx, y2 = iy + dy, z2 = iz + dz;
              if ((dx == 0 && dy == 0 && dz == 0) || x2 < 0 || y2 < 0 ||
                  z2 < 0 || x2 >= nx || y2 >= ny || z2 >= nz) {
                continue;
              }
              const std::size_t k2 = index(x2, y2, z2);
              if (usable(k2) && v[k2] > v[k]) {
                peak = false;
                break;
              }
            }
          }
        }
        if (peak) {
          const auto centre = raster.CellCentre(ix, iy, iz);
          peaks.push_back(
              {centre[0], centre[1], centre[2], v[k], raster.confidence[k]});
        }
      }
    }
  }
  return kernel_dmv_detail::SelectSources(
      std::move(peaks), options, background,
      [](const GasHotSpot3d& a, const GasHotSpot3d& b) {
        return (a.x_m - b.x_m) * (a.x_m - b.x_m) +
               (a.y_m - b.y_m) * (a.y_m - b.y_m) +
               (a.z_m - b.z_m) * (a.z_m - b.z_m);
      });
}

}  // namespace canary::mapping
