// Gas distribution map by Kernel DM+V (Lilienthal, Reggente, Trincavelli,
// Blanco, Gonzalez, IROS 2009), with the time-dependent weighting of
// TD Kernel DM+V (Asadi & Lilienthal, ECMR 2015) as an option.
//
// Per cell k of a regular grid, with N(d, s) the univariate Gaussian
// exp(-d^2 / 2s^2) / (sqrt(2 pi) s) and d the distance from a reading to the
// cell's centre:
//   weight      Omega_k = sum_i N(d_ik, sigma) phi_i
//   readings    R_k     = sum_i N(d_ik, sigma) phi_i r_i
//   confidence  alpha_k = 1 - exp(-Omega_k^2 / sigma_Omega^2)
//   mean        m_k     = alpha_k R_k / Omega_k + (1 - alpha_k) r0
//   variance    v_k     = alpha_k V_k / Omega_k + (1 - alpha_k) v0,
//               V_k     = sum_i N(d_ik, sigma) phi_i (r_i - m_k(i))^2
// where k(i) is the cell holding reading i, r0 the (phi-weighted) mean of all
// readings, v0 the weighted mean of all (r_i - m_k(i))^2, and
// phi_i = exp(-beta (t* - t_i)) with t* the newest reading's time (phi = 1
// when beta is 0). Kernels are cut at cutoff_widths x sigma, so adding a
// reading costs O((cutoff sigma / c)^2).
//
// The mean needs only Omega and R, which the map keeps per cell and updates
// as readings arrive. The variance needs each reading's residual against the
// final mean (the paper's second pass), so the map keeps the readings and
// computes it when a raster is drawn. Units are whatever the readings are in
// (ppm, %vol, or a normalised response); positions are in the site frame.
#ifndef CANARY_MAPPING_GAS_KERNEL_DMV_H_
#define CANARY_MAPPING_GAS_KERNEL_DMV_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <unordered_map>
#include <utility>
#include <vector>

#include "common/result.h"
#include "mapping/gas/recency_weights.h"

namespace canary::mapping {

struct GasReading {
  double x_m = 0;  // Site frame, metres.
  double y_m = 0;
  double value = 0;   // Concentration in the map's unit.
  double time_s = 0;  // Read only with recency_decay_per_s > 0.
};

// Cells gas cannot pass (walls, from an occupancy map), on the gas map's
// own grid: cell (ix, iy) covers [ix c, (ix + 1) c) x [iy c, (iy + 1) c).
// With barriers a reading's kernel reaches only the cells connected to its
// own through free cells (4-neighbours) within the cutoff, so it does not
// spread through a wall into the next roadway; it still goes round a
// corner, as gas does.
struct GasBarriers {
  double cell_size_m = 0;  // Must equal the map's.
  int64_t ix0 = 0, iy0 = 0;
  int64_t width = 0, height = 0;
  std::vector<uint8_t> blocked;  // Row-major, row 0 at iy0; 1 blocked.

  bool Blocked(int64_t ix, int64_t iy) const {
    const int64_t col = ix - ix0, row = iy - iy0;
    if (col < 0 || row < 0 || col >= width || row >= height) return false;
    return blocked[static_cast<std::size_t>(row * width + col)] != 0;
  }
  // The barrier cells holding 'points' (site frame, metres; e.g. the
  // centres of an occupancy map's occupied cells) on cells of cell_size_m.
  static GasBarriers FromPoints(
      double cell_size_m, const std::vector<std::pair<double, double>>& points);
};

struct KernelDmvOptions {
  // sigma: how far one reading is extrapolated (the model's complexity).
  // The paper learns 0.9-1.2 m indoors and outdoors; choose it by
  // cross-validation (CrossValidate below) for a new site.
  double kernel_width_m = 1.0;
  // c: the grid's cell size. Its influence is weak (the paper).
  double cell_size_m = 0.1;
  // Kernels are evaluated out to this many sigma (the paper's 4 sigma).
  double cutoff_widths = 4.0;
  // sigma_Omega, the soft threshold between little and enough weight for a
  // cell to trust its own readings. 0 ties it to sigma as the paper does:
  // N(0, sigma) = 1 / (sqrt(2 pi) sigma), the weight of one reading on its
  // own cell.
  double confidence_scale = 0;
  // beta of TD Kernel DM+V, 1/s: a reading's weight halves every
  // ln 2 / beta seconds behind the newest one. 0: time does not matter.
  double recency_decay_per_s = 0;
  // Readings further than this from the site origin are refused as a
  // position outside the map (a unit or frame mistake, not a place).
  double max_abs_coordinate_m = 100000;
  // Walls; null: none. Shared, never changed once the map holds readings
  // (Move takes a kernel out as it was put in).
  std::shared_ptr<const GasBarriers> barriers;
};

// Mean, variance and confidence over a rectangle of whole cells.
struct GasMapRaster {
  double origin_x_m = 0;  // Lower-left corner of cell (0, 0), site frame.
  double origin_y_m = 0;
  double cell_size_m = 0;
  int width = 0;  // Cells along x.
  int height = 0;
  // Row-major, row 0 at the lowest y; width x height each.
  std::vector<double> mean;
  std::vector<double> variance;
  std::vector<double> confidence;  // alpha, in [0, 1).
  std::vector<double> weight;      // Omega.
  double background_mean = 0;      // r0.
  double background_variance = 0;  // v0.

  // Index of the cell holding (x_m, y_m), or -1 outside the raster.
  int64_t CellIndex(double x_m, double y_m) const;
  double CellCentreX(int col) const {
    return origin_x_m + (col + 0.5) * cell_size_m;
  }
  double CellCentreY(int row) const {
    return origin_y_m + (row + 0.5) * cell_size_m;
  }
};

class KernelDmvMap {
 public:
  // Fails on a non-positive or non-finite width, cell size or cutoff, a
  // negative confidence scale or decay, or a kernel so much wider than the
  // cells that one reading would touch more than a million of them.
  static Result<KernelDmvMap> Create(const KernelDmvOptions& options);

  // Adds one reading; touches only the cells of its kernel. Refuses (and
  // changes nothing) a non-finite position, value or time, or a position
  // beyond max_abs_coordinate_m. Cost: O((cutoff_widths sigma / c)^2).
  Status Add(const GasReading& reading);
  // Moves reading 'index' (in the order added) to (x_m, y_m): SLAM found
  // out later where it really was. Refuses (changing nothing) a bad index
  // or a position Add would refuse. Cost: two kernels.
  Status Move(std::size_t index, double x_m, double y_m);

  // Draws the cells covering [min_x_m, max_x_m] x [min_y_m, max_y_m] (site
  // frame, snapped outwards to whole cells). Fails on an empty or inverted
  // rectangle, non-finite bounds, or more than max_cells cells. Cost: the
  // cells, plus the kernels of the readings near the rectangle, plus one
  // pass over all readings for v0.
  Result<GasMapRaster> Render(double min_x_m, double min_y_m, double max_x_m,
                              double max_y_m,
                              std::size_t max_cells = 16'000'000) const;
  // Render over the readings' bounding box grown by margin_m; fails when
  // the map is empty.
  Result<GasMapRaster> RenderAll(double margin_m,
                                 std::size_t max_cells = 16'000'000) const;

  std::size_t size() const { return readings_.size(); }
  bool empty() const { return readings_.empty(); }
  const std::vector<GasReading>& readings() const { return readings_; }
  const KernelDmvOptions& options() const { return options_; }
  // sigma_Omega in use (the option, or N(0, sigma)).
  double confidence_scale() const { return confidence_scale_; }
  // r0 at the newest reading's time; 0 for an empty map.
  double BackgroundMean() const;

 private:
  static constexpr int kTileBits = 5;  // 32 x 32 cells per tile.
  static constexpr int kTileCells = 1 << kTileBits;
  struct Tile {
    // Omega and R per cell, at each reading's stored scale (RecencyWeights).
    std::vector<double> weight = std::vector<double>(kTileCells * kTileCells);
    std::vector<double> weighted = std::vector<double>(kTileCells * kTileCells);
  };

  explicit KernelDmvMap(const KernelDmvOptions& options);
  // For cells first .. first + count - 1 along one axis: the squared
  // distance of each centre from centre_m and exp(-d^2 / 2 sigma^2); the
  // kernel is their product over the two axes (it separates).
  void AxisFactors(double centre_m, int64_t first, int64_t count,
                   std::vector<double>* d2, std::vector<double>* factor) const;
  Status CheckPosition(double x_m, double y_m) const;
  // Adds sign times the reading's kernel to the cells' sums.
  void Splat(const GasReading& reading, double sign);
  // With barriers: which cells of the window [ix0, ix0 + w) x [iy0, iy0 + h)
  // the reading's kernel reaches (1), into 'mask'. Without: false.
  bool Reach(const GasReading& r, int64_t ix0, int64_t iy0, int64_t w,
             int64_t h, std::vector<char>* mask,
             std::vector<int64_t>* queue) const;
  // Multiplies every stored sum by f (RecencyWeights rebased).
  void Rescale(double f);
  // Omega and R of cell (ix, iy) at the newest reading's time.
  void CellSums(int64_t ix, int64_t iy, double* weight, double* weighted) const;

  KernelDmvOptions options_;
  double confidence_scale_ = 0;
  double cutoff_m_ = 0;
  std::unordered_map<int64_t, Tile> tiles_;
  std::vector<GasReading> readings_;
  std::vector<double> dx2_, dy2_, fx_, fy_;  // Add's scratch.
  std::vector<char> reach_;
  std::vector<int64_t> queue_;
  RecencyWeights recency_;
  // Sums over all readings of phi and phi r (stored scale), for r0.
  double total_scale_ = 0;
  double total_scaled_value_ = 0;
};

// The map's prediction at each test reading's cell against its value:
// NLPD = 1/(2n) sum [log v + (r - m)^2 / v] + log(2 pi) / 2 (the paper's
// Eq. 7; lower is better). Variances below variance_floor count as the
// floor, so a constant training set gives a finite figure. Fails on an
// empty test set or map, or a non-positive floor.
Result<double> PredictiveNlpd(const KernelDmvMap& map,
                              const std::vector<GasReading>& test,
                              double variance_floor = 1e-9);

struct CrossValidationScore {
  double kernel_width_m = 0;
  double cell_size_m = 0;
  double mean_nlpd = 0;  // Over the folds.
  double worst_nlpd = 0;
};

// k-fold cross-validation: fold_of[i] in [0, folds) names reading i's fold;
// each fold is predicted by a map of the others, for every candidate (sigma,
// c) pair (the other options from 'base'). With train_on_fold the roles
// swap: each fold alone trains and the rest is predicted (the paper's
// parameter search trains on 5 % and tests on 95 %). Candidates come back in
// the order given. Fails on mismatched sizes, a fold out of range or left
// empty, or when 'cancel' returns true (asked before each map is built).
// 'progress' (optional) is told (done, total) maps.
Result<std::vector<CrossValidationScore>> CrossValidate(
    const std::vector<GasReading>& readings, const std::vector<int>& fold_of,
    int folds, bool train_on_fold, const KernelDmvOptions& base,
    const std::vector<std::pair<double, double>>& width_and_cell_m,
    const std::function<bool()>& cancel = {},
    const std::function<void(int, int)>& progress = {});

// Min-max normalisation to [0, 1] as in the paper's Eq. 2, so NLPD figures
// compare with the published ones across units.
struct ValueRange {
  double min = 0;
  double max = 1;
};
ValueRange RangeOf(const std::vector<GasReading>& readings);
std::vector<GasReading> Normalised(const std::vector<GasReading>& readings,
                                   const ValueRange& range);

struct GasHotSpot {
  double x_m = 0;  // Centre of the peak's cell, site frame.
  double y_m = 0;
  double value = 0;  // The field's value there.
  double confidence = 0;
};

enum class GasField { kMean, kVariance };

struct HotSpotOptions {
  GasField field = GasField::kMean;
  double min_confidence = 0.5;  // alpha at the peak.
  double min_separation_m = 3.0;
  int max_count = 3;
  // A peak whose excess over the background is under this fraction of the
  // highest peak's is the noise around a source, not a second one.
  double min_relative_excess = 0.2;
  // With support readings: how far from one of them a peak may lie.
  double max_support_distance_m = 1.0;
  // A peak must reach this (the field's unit): the station asks half the
  // gas's A1 level, so noise on a clean background is nobody's source.
  double min_value = -std::numeric_limits<double>::infinity();
};

// Suspected sources: local maxima of the mean or the variance field (a cell
// at least as high as its eight neighbours and higher than the background),
// where confidence is at least min_confidence, highest first, none within
// min_separation_m of a higher one. The paper finds the variance maximum
// often nearer the true source than the mean's.
// With 'support' given, the field is cut to the cells within
// max_support_distance_m of one of those readings before peaks are sought:
// a maximum further out is an extrapolation, not a suspected source.
// Cost: the raster, plus the support's readings x (distance / cell)^2.
std::vector<GasHotSpot> FindHotSpots(
    const GasMapRaster& raster, const HotSpotOptions& options,
    const std::vector<GasReading>* support = nullptr);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_KERNEL_DMV_H_
