#include "mapping/gas/kernel_dmv.h"

#include <algorithm>
#include <cmath>
#include <limits>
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

// Tile (ix >> bits, iy >> bits) packed in 64 bits; the shifts floor, so
// negative cells land in negative tiles.
int64_t TileKey(int64_t ix, int64_t iy, int bits) {
  const auto tx = static_cast<uint64_t>(ix >> bits);
  const auto ty = static_cast<uint64_t>(iy >> bits);
  return static_cast<int64_t>((tx << 32) ^ (ty & 0xffffffffULL));
}

}  // namespace

int64_t GasMapRaster::CellIndex(double x_m, double y_m) const {
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || cell_size_m <= 0) return -1;
  const double col = std::floor((x_m - origin_x_m) / cell_size_m);
  const double row = std::floor((y_m - origin_y_m) / cell_size_m);
  if (col < 0 || row < 0 || col >= width || row >= height) return -1;
  return static_cast<int64_t>(row) * width + static_cast<int64_t>(col);
}

KernelDmvMap::KernelDmvMap(const KernelDmvOptions& options)
    : options_(options), recency_(options.recency_decay_per_s) {
  const double peak = 1.0 / (std::sqrt(2 * kPi) * options.kernel_width_m);
  confidence_scale_ =
      options.confidence_scale > 0 ? options.confidence_scale : peak;
  cutoff_m_ = options.cutoff_widths * options.kernel_width_m;
}

Result<KernelDmvMap> KernelDmvMap::Create(const KernelDmvOptions& options) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(options.kernel_width_m) || !positive(options.cell_size_m) ||
      !positive(options.cutoff_widths)) {
    return MakeError("bad_gas_map_options",
                     "kernel width, cell size and cutoff must be positive");
  }
  if (!std::isfinite(options.confidence_scale) ||
      options.confidence_scale < 0 ||
      !std::isfinite(options.recency_decay_per_s) ||
      options.recency_decay_per_s < 0) {
    return MakeError("bad_gas_map_options",
                     "confidence scale and recency decay must be >= 0");
  }
  if (!positive(options.max_abs_coordinate_m)) {
    return MakeError("bad_gas_map_options",
                     "max_abs_coordinate_m must be positive");
  }
  // Tile indices must fit 32 bits each.
  if (options.max_abs_coordinate_m / options.cell_size_m > 1e10) {
    return MakeError("bad_gas_map_options",
                     "cells too small for max_abs_coordinate_m");
  }
  const double cells_across =
      2 * options.cutoff_widths * options.kernel_width_m / options.cell_size_m;
  if (cells_across * cells_across > 1e6) {
    return MakeError("bad_gas_map_options",
                     "kernel of " + std::to_string(options.kernel_width_m) +
                         " m on " + std::to_string(options.cell_size_m) +
                         " m cells would touch more than a million cells "
                         "per reading");
  }
  if (options.barriers) {
    const GasBarriers& b = *options.barriers;
    if (b.cell_size_m != options.cell_size_m || b.width < 0 || b.height < 0 ||
        b.blocked.size() != static_cast<std::size_t>(b.width * b.height)) {
      return MakeError("bad_gas_map_options",
                       "barriers must be on the map's cells (" +
                           std::to_string(options.cell_size_m) + " m)");
    }
  }
  return KernelDmvMap(options);
}

void KernelDmvMap::AxisFactors(double centre_m, int64_t first, int64_t count,
                               std::vector<double>* d2,
                               std::vector<double>* factor) const {
  const double c = options_.cell_size_m;
  const double s = options_.kernel_width_m;
  d2->resize(static_cast<std::size_t>(count));
  factor->resize(static_cast<std::size_t>(count));
  for (int64_t i = 0; i < count; ++i) {
    const double d = (first + i + 0.5) * c - centre_m;
    (*d2)[static_cast<std::size_t>(i)] = d * d;
    (*factor)[static_cast<std::size_t>(i)] = std::exp(-d * d / (2 * s * s));
  }
}

GasBarriers GasBarriers::FromPoints(
    double cell_size_m, const std::vector<std::pair<double, double>>& points) {
  GasBarriers b;
  b.cell_size_m = cell_size_m;
  if (points.empty() || !(cell_size_m > 0)) return b;
  int64_t x0 = INT64_MAX, y0 = INT64_MAX, x1 = INT64_MIN, y1 = INT64_MIN;
  for (const auto& [x, y] : points) {
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    x0 = std::min(x0, FloorToCell(x, cell_size_m));
    x1 = std::max(x1, FloorToCell(x, cell_size_m));
    y0 = std::min(y0, FloorToCell(y, cell_size_m));
    y1 = std::max(y1, FloorToCell(y, cell_size_m));
  }
  if (x0 > x1) return b;
  b.ix0 = x0;
  b.iy0 = y0;
  b.width = x1 - x0 + 1;
  b.height = y1 - y0 + 1;
  b.blocked.assign(static_cast<std::size_t>(b.width * b.height), 0);
  for (const auto& [x, y] : points) {
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    b.blocked[static_cast<std::size_t>((FloorToCell(y, cell_size_m) - y0) *
                                           b.width +
                                       (FloorToCell(x, cell_size_m) - x0))] = 1;
  }
  return b;
}

bool KernelDmvMap::Reach(const GasReading& r, int64_t ix0, int64_t iy0,
                         int64_t w, int64_t h, std::vector<char>* mask,
                         std::vector<int64_t>* queue) const {
  if (!options_.barriers) return false;
  const GasBarriers& b = *options_.barriers;
  const double c = options_.cell_size_m;
  mask->assign(static_cast<std::size_t>(w * h), 0);
  queue->clear();
  const int64_t sx = FloorToCell(r.x_m, c) - ix0;
  const int64_t sy = FloorToCell(r.y_m, c) - iy0;
  if (sx < 0 || sy < 0 || sx >= w || sy >= h) return true;
  const double cutoff2 = cutoff_m_ * cutoff_m_;
  auto inside = [&](int64_t col, int64_t row) {
    const double dx = (ix0 + col + 0.5) * c - r.x_m;
    const double dy = (iy0 + row + 0.5) * c - r.y_m;
    return dx * dx + dy * dy <= cutoff2;
  };
  // The reading's own cell counts even when a coarse barrier cell covers
  // it (a robot beside a wall).
  (*mask)[static_cast<std::size_t>(sy * w + sx)] = 1;
  queue->push_back(sy * w + sx);
  for (std::size_t head = 0; head < queue->size(); ++head) {
    const int64_t k = (*queue)[head];
    const int64_t col = k % w, row = k / w;
    const int64_t next[4][2] = {
        {col + 1, row}, {col - 1, row}, {col, row + 1}, {col, row - 1}};
    for (const auto& n : next) {
      if (n[0] < 0 || n[1] < 0 || n[0] >= w || n[1] >= h) continue;
      const auto nk = static_cast<std::size_t>(n[1] * w + n[0]);
      if ((*mask)[nk] || !inside(n[0], n[1]) ||
          b.Blocked(ix0 + n[0], iy0 + n[1])) {
        continue;
      }
      (*mask)[nk] = 1;
      queue->push_back(static_cast<int64_t>(nk));
    }
  }
  return true;
}

void KernelDmvMap::Rescale(double f) {
  for (auto& [key, tile] : tiles_) {
    for (double& w : tile.weight) w *= f;
    for (double& w : tile.weighted) w *= f;
  }
  total_scale_ *= f;
  total_scaled_value_ *= f;
}

Status KernelDmvMap::CheckPosition(double x_m, double y_m) const {
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) {
    return MakeError("bad_gas_reading", "non-finite position");
  }
  if (std::abs(x_m) > options_.max_abs_coordinate_m ||
      std::abs(y_m) > options_.max_abs_coordinate_m) {
    return MakeError("position_outside_map",
                     "reading at (" + std::to_string(x_m) + ", " +
                         std::to_string(y_m) + ") m is beyond the map's " +
                         std::to_string(options_.max_abs_coordinate_m) +
                         " m from the site origin");
  }
  return OkStatus();
}

Status KernelDmvMap::Add(const GasReading& reading) {
  if (!std::isfinite(reading.value) || !std::isfinite(reading.time_s)) {
    return MakeError("bad_gas_reading", "non-finite position, value or time");
  }
  if (auto s = CheckPosition(reading.x_m, reading.y_m); !s) return s;
  if (std::abs(reading.value) > kMaxAbsValue) {
    return MakeError("bad_gas_reading", "value out of range");
  }

  if (const double f = recency_.Observe(reading.time_s, readings_.empty());
      f != 1) {
    Rescale(f);
  }
  Splat(reading, 1.0);
  const double scale = recency_.StoredScale(reading.time_s);
  total_scale_ += scale;
  total_scaled_value_ += scale * reading.value;
  readings_.push_back(reading);
  return OkStatus();
}

Status KernelDmvMap::Move(std::size_t index, double x_m, double y_m) {
  if (index >= readings_.size()) {
    return MakeError("bad_argument", "no reading " + std::to_string(index));
  }
  if (auto s = CheckPosition(x_m, y_m); !s) return s;
  GasReading& r = readings_[index];
  // The sums are linear in the readings: take its kernel out where it was
  // and put it in where it is now.
  Splat(r, -1.0);
  r.x_m = x_m;
  r.y_m = y_m;
  Splat(r, 1.0);
  return OkStatus();
}

void KernelDmvMap::Splat(const GasReading& reading, double sign) {
  const double scale = sign * recency_.StoredScale(reading.time_s);
  const double c = options_.cell_size_m;
  const int64_t ix0 = FloorToCell(reading.x_m - cutoff_m_, c);
  const int64_t ix1 = FloorToCell(reading.x_m + cutoff_m_, c);
  const int64_t iy0 = FloorToCell(reading.y_m - cutoff_m_, c);
  const int64_t iy1 = FloorToCell(reading.y_m + cutoff_m_, c);
  const double cutoff2 = cutoff_m_ * cutoff_m_;
  AxisFactors(reading.x_m, ix0, ix1 - ix0 + 1, &dx2_, &fx_);
  AxisFactors(reading.y_m, iy0, iy1 - iy0 + 1, &dy2_, &fy_);
  const int64_t kw = ix1 - ix0 + 1;
  const bool walls =
      Reach(reading, ix0, iy0, kw, iy1 - iy0 + 1, &reach_, &queue_);
  const double peak = scale / (std::sqrt(2 * kPi) * options_.kernel_width_m);
  for (int64_t iy = iy0; iy <= iy1; ++iy) {
    const std::size_t j = static_cast<std::size_t>(iy - iy0);
    const double wy = peak * fy_[j];
    Tile* tile = nullptr;
    int64_t tile_x = 0;
    for (int64_t ix = ix0; ix <= ix1; ++ix) {
      const std::size_t i = static_cast<std::size_t>(ix - ix0);
      if (dx2_[i] + dy2_[j] > cutoff2) continue;
      if (walls && !reach_[j * static_cast<std::size_t>(kw) + i]) continue;
      if (tile == nullptr || (ix >> kTileBits) != tile_x) {
        tile = &tiles_[TileKey(ix, iy, kTileBits)];
        tile_x = ix >> kTileBits;
      }
      const int cell = static_cast<int>((iy & (kTileCells - 1)) * kTileCells +
                                        (ix & (kTileCells - 1)));
      const double w = wy * fx_[i];
      tile->weight[cell] += w;
      tile->weighted[cell] += w * reading.value;
    }
  }
}

void KernelDmvMap::CellSums(int64_t ix, int64_t iy, double* weight,
                            double* weighted) const {
  const auto it = tiles_.find(TileKey(ix, iy, kTileBits));
  if (it == tiles_.end()) {
    *weight = 0;
    *weighted = 0;
    return;
  }
  const int cell = static_cast<int>((iy & (kTileCells - 1)) * kTileCells +
                                    (ix & (kTileCells - 1)));
  const double s = recency_.ToNewest();
  *weight = it->second.weight[cell] * s;
  *weighted = it->second.weighted[cell] * s;
}

double KernelDmvMap::BackgroundMean() const {
  return total_scale_ > 0 ? total_scaled_value_ / total_scale_ : 0;
}

Result<GasMapRaster> KernelDmvMap::Render(double min_x_m, double min_y_m,
                                          double max_x_m, double max_y_m,
                                          std::size_t max_cells) const {
  if (!std::isfinite(min_x_m) || !std::isfinite(min_y_m) ||
      !std::isfinite(max_x_m) || !std::isfinite(max_y_m) || max_x_m < min_x_m ||
      max_y_m < min_y_m) {
    return MakeError("bad_gas_map_window", "empty or non-finite rectangle");
  }
  const double c = options_.cell_size_m;
  const int64_t ix0 = FloorToCell(min_x_m, c);
  const int64_t iy0 = FloorToCell(min_y_m, c);
  const int64_t width = FloorToCell(max_x_m, c) - ix0 + 1;
  const int64_t height = FloorToCell(max_y_m, c) - iy0 + 1;
  if (width <= 0 || height <= 0 ||
      static_cast<double>(width) * static_cast<double>(height) >
          static_cast<double>(max_cells)) {
    return MakeError("gas_map_window_too_large",
                     std::to_string(width) + " x " + std::to_string(height) +
                         " cells is more than the limit of " +
                         std::to_string(max_cells));
  }

  GasMapRaster out;
  out.origin_x_m = ix0 * c;
  out.origin_y_m = iy0 * c;
  out.cell_size_m = c;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  const std::size_t cells = static_cast<std::size_t>(width * height);
  out.mean.assign(cells, 0);
  out.variance.assign(cells, 0);
  out.confidence.assign(cells, 0);
  out.weight.assign(cells, 0);
  const double r0 = BackgroundMean();
  out.background_mean = r0;

  std::vector<double> weighted(cells, 0);
  for (int64_t row = 0; row < height; ++row) {
    for (int64_t col = 0; col < width; ++col) {
      const std::size_t k = static_cast<std::size_t>(row * width + col);
      CellSums(ix0 + col, iy0 + row, &out.weight[k], &weighted[k]);
      out.confidence[k] = Confidence(out.weight[k], confidence_scale_);
      out.mean[k] =
          MeanFromSums(out.weight[k], weighted[k], r0, confidence_scale_);
    }
  }

  // Second pass: every reading's residual against the mean of its own cell
  // (which may lie outside the rectangle), for v0 and the variance sums.
  const double lo_x = out.origin_x_m - cutoff_m_;
  const double hi_x = out.origin_x_m + width * c + cutoff_m_;
  const double lo_y = out.origin_y_m - cutoff_m_;
  const double hi_y = out.origin_y_m + height * c + cutoff_m_;
  const double cutoff2 = cutoff_m_ * cutoff_m_;
  std::vector<double> spread(cells, 0);
  std::vector<double> dx2, dy2, fx, fy;
  std::vector<char> reach;
  std::vector<int64_t> queue;
  const double peak = 1.0 / (std::sqrt(2 * kPi) * options_.kernel_width_m);
  double phi_sum = 0;
  double phi_residual2_sum = 0;
  for (const GasReading& r : readings_) {
    const double phi = recency_.Phi(r.time_s);
    double w = 0;
    double wr = 0;
    CellSums(FloorToCell(r.x_m, c), FloorToCell(r.y_m, c), &w, &wr);
    const double e = r.value - MeanFromSums(w, wr, r0, confidence_scale_);
    const double e2 = e * e;
    phi_sum += phi;
    phi_residual2_sum += phi * e2;
    if (r.x_m < lo_x || r.x_m > hi_x || r.y_m < lo_y || r.y_m > hi_y) {
      continue;
    }
    const int64_t c0 =
        std::max<int64_t>(0, FloorToCell(r.x_m - cutoff_m_, c) - ix0);
    const int64_t c1 =
        std::min<int64_t>(width - 1, FloorToCell(r.x_m + cutoff_m_, c) - ix0);
    const int64_t w0 =
        std::max<int64_t>(0, FloorToCell(r.y_m - cutoff_m_, c) - iy0);
    const int64_t w1 =
        std::min<int64_t>(height - 1, FloorToCell(r.y_m + cutoff_m_, c) - iy0);
    AxisFactors(r.x_m, ix0 + c0, c1 - c0 + 1, &dx2, &fx);
    AxisFactors(r.y_m, iy0 + w0, w1 - w0 + 1, &dy2, &fy);
    // With walls, the cells the kernel reaches over its whole window (a
    // path may leave the rectangle and come back).
    const int64_t kx0 = FloorToCell(r.x_m - cutoff_m_, c);
    const int64_t ky0 = FloorToCell(r.y_m - cutoff_m_, c);
    const int64_t kw = FloorToCell(r.x_m + cutoff_m_, c) - kx0 + 1;
    const bool walls =
        Reach(r, kx0, ky0, kw, FloorToCell(r.y_m + cutoff_m_, c) - ky0 + 1,
              &reach, &queue);
    const double amount = peak * phi * e2;
    for (int64_t row = w0; row <= w1; ++row) {
      const std::size_t j = static_cast<std::size_t>(row - w0);
      const double wy = amount * fy[j];
      double* out_row = &spread[static_cast<std::size_t>(row * width)];
      const int64_t reach_row = (iy0 + row - ky0) * kw + (ix0 - kx0);
      for (int64_t col = c0; col <= c1; ++col) {
        const std::size_t i = static_cast<std::size_t>(col - c0);
        if (dx2[i] + dy2[j] > cutoff2) continue;
        if (walls && !reach[static_cast<std::size_t>(reach_row + col)])
          continue;
        out_row[col] += wy * fx[i];
      }
    }
  }
  const double v0 = phi_sum > 0 ? phi_residual2_sum / phi_sum : 0;
  out.background_variance = v0;
  kernel_dmv_detail::FinishVariance(out.confidence, out.weight, spread, v0,
                                    &out.variance);
  return out;
}

Result<GasMapRaster> KernelDmvMap::RenderAll(double margin_m,
                                             std::size_t max_cells) const {
  if (readings_.empty()) {
    return MakeError("empty_gas_map", "the map has no readings");
  }
  if (!std::isfinite(margin_m) || margin_m < 0) {
    return MakeError("bad_gas_map_window", "margin must be >= 0");
  }
  double min_x = readings_[0].x_m, max_x = min_x;
  double min_y = readings_[0].y_m, max_y = min_y;
  for (const GasReading& r : readings_) {
    min_x = std::min(min_x, r.x_m);
    max_x = std::max(max_x, r.x_m);
    min_y = std::min(min_y, r.y_m);
    max_y = std::max(max_y, r.y_m);
  }
  return Render(min_x - margin_m, min_y - margin_m, max_x + margin_m,
                max_y + margin_m, max_cells);
}

Result<double> PredictiveNlpd(const KernelDmvMap& map,
                              const std::vector<GasReading>& test,
                              double variance_floor) {
  if (test.empty() || map.empty()) {
    return MakeError("empty_gas_data", "NLPD needs a map and test readings");
  }
  if (!std::isfinite(variance_floor) || variance_floor <= 0) {
    return MakeError("bad_argument", "variance floor must be positive");
  }
  double min_x = test[0].x_m, max_x = min_x;
  double min_y = test[0].y_m, max_y = min_y;
  for (const GasReading& r : test) {
    if (!std::isfinite(r.x_m) || !std::isfinite(r.y_m) ||
        !std::isfinite(r.value)) {
      return MakeError("bad_gas_reading", "non-finite test reading");
    }
    min_x = std::min(min_x, r.x_m);
    max_x = std::max(max_x, r.x_m);
    min_y = std::min(min_y, r.y_m);
    max_y = std::max(max_y, r.y_m);
  }
  auto raster = map.Render(min_x, min_y, max_x, max_y);
  if (!raster) return Unexpected{raster.error()};
  double sum = 0;
  for (const GasReading& r : test) {
    const int64_t k = raster->CellIndex(r.x_m, r.y_m);
    if (k < 0) continue;  // Cannot happen: the raster covers every point.
    const auto i = static_cast<std::size_t>(k);
    sum += kernel_dmv_detail::NlpdTerm(r.value, raster->mean[i],
                                       raster->variance[i], variance_floor);
  }
  return kernel_dmv_detail::Nlpd(sum, test.size());
}

Result<std::vector<CrossValidationScore>> CrossValidate(
    const std::vector<GasReading>& readings, const std::vector<int>& fold_of,
    int folds, bool train_on_fold, const KernelDmvOptions& base,
    const std::vector<std::pair<double, double>>& width_and_cell_m,
    const std::function<bool()>& cancel,
    const std::function<void(int, int)>& progress) {
  if (readings.size() != fold_of.size()) {
    return MakeError("bad_argument", "one fold per reading");
  }
  if (folds < 2) return MakeError("bad_argument", "at least two folds");
  std::vector<std::size_t> fold_size(static_cast<std::size_t>(folds), 0);
  for (int f : fold_of) {
    if (f < 0 || f >= folds) {
      return MakeError("bad_argument", "fold out of range");
    }
    ++fold_size[static_cast<std::size_t>(f)];
  }
  for (std::size_t n : fold_size) {
    if (n == 0) return MakeError("bad_argument", "a fold is empty");
  }

  std::vector<CrossValidationScore> scores;
  const int total = folds * static_cast<int>(width_and_cell_m.size());
  int done = 0;
  for (const auto& [width_m, cell_m] : width_and_cell_m) {
    KernelDmvOptions options = base;
    options.kernel_width_m = width_m;
    options.cell_size_m = cell_m;
    CrossValidationScore score;
    score.kernel_width_m = width_m;
    score.cell_size_m = cell_m;
    score.worst_nlpd = -std::numeric_limits<double>::infinity();
    double sum = 0;
    for (int f = 0; f < folds; ++f) {
      if (cancel && cancel()) return MakeError("cancelled", "cancelled");
      auto map = KernelDmvMap::Create(options);
      if (!map) return Unexpected{map.error()};
      std::vector<GasReading> test;
      for (std::size_t i = 0; i < readings.size(); ++i) {
        const bool in_fold = fold_of[i] == f;
        if (in_fold == train_on_fold) {
          auto added = map->Add(readings[i]);
          if (!added) return Unexpected{added.error()};
        } else {
          test.push_back(readings[i]);
        }
      }
      auto nlpd = PredictiveNlpd(*map, test);
      if (!nlpd) return Unexpected{nlpd.error()};
      sum += *nlpd;
      score.worst_nlpd = std::max(score.worst_nlpd, *nlpd);
      if (progress) progress(++done, total);
    }
    score.mean_nlpd = sum / folds;
    scores.push_back(score);
  }
  return scores;
}

ValueRange RangeOf(const std::vector<GasReading>& readings) {
  ValueRange range;
  if (readings.empty()) return range;
  range.min = range.max = readings[0].value;
  for (const GasReading& r : readings) {
    range.min = std::min(range.min, r.value);
    range.max = std::max(range.max, r.value);
  }
  return range;
}

std::vector<GasReading> Normalised(const std::vector<GasReading>& readings,
                                   const ValueRange& range) {
  const double span = range.max - range.min;
  std::vector<GasReading> out = readings;
  for (GasReading& r : out) {
    r.value = span > 0 ? (r.value - range.min) / span : 0;
  }
  return out;
}

std::vector<GasHotSpot> FindHotSpots(const GasMapRaster& raster,
                                     const HotSpotOptions& options,
                                     const std::vector<GasReading>* support) {
  const GasField field = options.field;
  const double min_confidence = options.min_confidence;
  const double max_support_distance_m = options.max_support_distance_m;
  const std::vector<double>& v =
      field == GasField::kMean ? raster.mean : raster.variance;
  const double background = field == GasField::kMean
                                ? raster.background_mean
                                : raster.background_variance;
  std::vector<GasHotSpot> peaks;
  const int w = raster.width;
  const int h = raster.height;
  if (v.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h)) {
    return peaks;
  }
  // With a support set, only cells within reach of a reading take part,
  // as candidates and as neighbours: the field is cut to where it was
  // measured, so the end of a rising track is a peak.
  std::vector<char> inside;
  if (support != nullptr) {
    inside.assign(v.size(), 0);
    const double c = raster.cell_size_m;
    const double reach2 = max_support_distance_m * max_support_distance_m;
    for (const GasReading& r : *support) {
      const int c0 = std::max(
          0, static_cast<int>(std::floor(
                 (r.x_m - max_support_distance_m - raster.origin_x_m) / c)));
      const int c1 = std::min(
          w - 1,
          static_cast<int>(std::floor(
              (r.x_m + max_support_distance_m - raster.origin_x_m) / c)));
      const int r0 = std::max(
          0, static_cast<int>(std::floor(
                 (r.y_m - max_support_distance_m - raster.origin_y_m) / c)));
      const int r1 = std::min(
          h - 1,
          static_cast<int>(std::floor(
              (r.y_m + max_support_distance_m - raster.origin_y_m) / c)));
      for (int row = r0; row <= r1; ++row) {
        const double dy = raster.CellCentreY(row) - r.y_m;
        for (int col = c0; col <= c1; ++col) {
          const double dx = raster.CellCentreX(col) - r.x_m;
          if (dx * dx + dy * dy <= reach2) {
            inside[static_cast<std::size_t>(row) * w + col] = 1;
          }
        }
      }
    }
  }
  auto usable = [&](std::size_t k) { return inside.empty() || inside[k]; };
  for (int row = 0; row < h; ++row) {
    for (int col = 0; col < w; ++col) {
      const std::size_t k = static_cast<std::size_t>(row) * w + col;
      if (!usable(k) || raster.confidence[k] < min_confidence ||
          !(v[k] > background) || v[k] < options.min_value) {
        continue;
      }
      bool peak = true;
      for (int dr = -1; dr <= 1 && peak; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const int r2 = row + dr;
          const int c2 = col + dc;
          if ((dr == 0 && dc == 0) || r2 < 0 || c2 < 0 || r2 >= h || c2 >= w) {
            continue;
          }
          const std::size_t k2 = static_cast<std::size_t>(r2) * w + c2;
          if (usable(k2) && v[k2] > v[k]) {
            peak = false;
            break;
          }
        }
      }
      if (peak) {
        peaks.push_back({raster.CellCentreX(col), raster.CellCentreY(row), v[k],
                         raster.confidence[k]});
      }
    }
  }
  return kernel_dmv_detail::SelectSources(
      std::move(peaks), options, background,
      [](const GasHotSpot& a, const GasHotSpot& b) {
        return (a.x_m - b.x_m) * (a.x_m - b.x_m) +
               (a.y_m - b.y_m) * (a.y_m - b.y_m);
      });
}

}  // namespace canary::mapping
