// Three-dimensional Kernel DM+V on voxels, for readings taken at height (a
// UAV's gas sensors, or sensors at several heights on a mast), after
// Reggente & Lilienthal, "Three-dimensional statistical gas distribution
// mapping in an uncontrolled indoor environment" (ISOEN 2009): the 2-D
// model of kernel_dmv.h with d the 3-D distance from a reading to a voxel
// centre. Gas layers (heavy H2S low, CH4 under the roof), so the vertical
// kernel width may differ from the horizontal one:
//   K(d) = exp(-(dx^2 + dy^2) / 2 sigma^2 - dz^2 / 2 sigma_z^2)
//          / (sqrt(2 pi) sigma)
// The normalisation is the 2-D map's, so sigma_Omega (the confidence
// scale) means the same: the weight of one reading on its own voxel.
// Kernels are cut at the ellipsoid of cutoff_widths sigmas, so a reading
// costs O((cutoff sigma / c)^2 (cutoff sigma_z / c)).
//
// Per voxel k: Omega_k = sum_i K phi_i, R_k = sum_i K phi_i r_i,
// alpha_k = 1 - exp(-Omega_k^2 / sigma_Omega^2), mean and variance as in
// kernel_dmv.h (the variance from each reading's residual against its own
// voxel's mean, computed when a raster is drawn), and TD Kernel DM+V's
// phi_i = exp(-beta (t* - t_i)) as an option. Positions in the site frame
// (x, y, z up), metres; values in the readings' unit.
#ifndef CANARY_MAPPING_GAS_KERNEL_DMV_3D_H_
#define CANARY_MAPPING_GAS_KERNEL_DMV_3D_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <unordered_map>
#include <vector>

#include "common/result.h"
#include "mapping/gas/kernel_dmv.h"
#include "mapping/gas/recency_weights.h"

namespace canary::mapping {

struct GasReading3d {
  double x_m = 0, y_m = 0, z_m = 0;  // Site frame, metres, z up.
  double value = 0;
  double time_s = 0;  // Read only with recency_decay_per_s > 0.
};

struct KernelDmv3dOptions {
  double kernel_width_m = 1.0;         // sigma, horizontal.
  double vertical_kernel_width_m = 0;  // sigma_z; 0: the same as sigma.
  double cell_size_m = 0.25;           // Voxel edge.
  double cutoff_widths = 4.0;
  double confidence_scale = 0;           // 0: N(0, sigma), as in 2-D.
  double recency_decay_per_s = 0;        // beta of TD Kernel DM+V.
  double max_abs_coordinate_m = 100000;  // Further is a frame mistake.
};

// Mean, variance and confidence over a box of whole voxels.
struct GasVoxelRaster {
  double origin_x_m = 0, origin_y_m = 0, origin_z_m = 0;  // Corner of (0,0,0).
  double cell_size_m = 0;
  int nx = 0, ny = 0, nz = 0;
  // Index (iz * ny + iy) * nx + ix; nx * ny * nz each.
  std::vector<double> mean, variance, confidence, weight;
  double background_mean = 0, background_variance = 0;

  // Index of the voxel holding the point, or -1 outside.
  int64_t CellIndex(double x_m, double y_m, double z_m) const;
  std::array<double, 3> CellCentre(int ix, int iy, int iz) const {
    return {origin_x_m + (ix + 0.5) * cell_size_m,
            origin_y_m + (iy + 0.5) * cell_size_m,
            origin_z_m + (iz + 0.5) * cell_size_m};
  }
  // The horizontal layer iz as a 2-D raster (for heatmaps and the 2-D hot
  // spot search); an empty raster for iz out of range.
  GasMapRaster Layer(int iz) const;
};

struct GasRegionRasters {
  std::vector<GasVoxelRaster> rasters;
  std::size_t skipped_regions = 0;
  std::size_t skipped_readings = 0;
};

class KernelDmv3dMap {
 public:
  // Fails on a non-positive or non-finite width, cell size or cutoff, a
  // negative confidence scale or decay, or kernels that would touch more
  // than four million voxels per reading.
  static Result<KernelDmv3dMap> Create(const KernelDmv3dOptions& options);

  // Adds one reading; touches only its kernel's voxels. Refuses (changing
  // nothing) a non-finite position, value or time, or a position beyond
  // max_abs_coordinate_m. Cost: O((cutoff sigma / c)^2 (cutoff sigma_z / c)).
  Status Add(const GasReading3d& reading);

  // Draws the voxels covering the box (snapped outwards to whole voxels).
  // Fails on an empty, inverted or non-finite box or more than max_cells
  // voxels. Cost: the voxels, the kernels of the readings near the box and
  // one pass over all readings.
  Result<GasVoxelRaster> Render(double min_x_m, double min_y_m, double min_z_m,
                                double max_x_m, double max_y_m, double max_z_m,
                                std::size_t max_cells = 16'000'000) const;
  // Over the readings' bounding box grown by margin_m; fails when empty.
  Result<GasVoxelRaster> RenderAll(double margin_m,
                                   std::size_t max_cells = 16'000'000) const;
  // The readings in groups far enough apart that no kernel reaches from
  // one group's box to another's, each drawn over its readings' bounding
  // box grown by margin_m: a far-off reading costs its own small box, not
  // a box spanning the site and it. Groups with the most readings first,
  // while the voxels drawn stay within max_cells; the rest are counted in
  // skipped_*. Fails when the map is empty or the margin is negative.
  // Cost: the voxels drawn, plus one pass over each group's readings.
  Result<GasRegionRasters> RenderRegions(
      double margin_m, std::size_t max_cells = 16'000'000) const;
  // The mean at one point (its voxel), without drawing a raster. O(1).
  double MeanAt(double x_m, double y_m, double z_m) const;

  std::size_t size() const { return readings_.size(); }
  const std::vector<GasReading3d>& readings() const { return readings_; }
  const KernelDmv3dOptions& options() const { return options_; }
  double BackgroundMean() const;

 private:
  static constexpr int kBlockBits = 4;  // 16 x 16 x 16 voxels per block.
  static constexpr int kBlockCells = 1 << kBlockBits;
  struct Block {
    std::vector<double> weight =
        std::vector<double>(kBlockCells * kBlockCells * kBlockCells);
    std::vector<double> weighted =
        std::vector<double>(kBlockCells * kBlockCells * kBlockCells);
  };

  explicit KernelDmv3dMap(const KernelDmv3dOptions& options);
  // exp(-(d/s)^2 / 2) per voxel along one axis, and (d/s)^2.
  void AxisFactors(double centre_m, double sigma_m, int64_t first,
                   int64_t count, std::vector<double>* u2,
                   std::vector<double>* factor) const;
  // Render over the readings listed (all of them when null): only those
  // can reach the box. The background variance is that of the readings
  // listed unless given.
  Result<GasVoxelRaster> RenderBox(
      const double lo_m[3], const double hi_m[3], std::size_t max_cells,
      const std::vector<std::size_t>* only,
      std::optional<double> background_variance) const;
  // phi-weighted mean squared residual of every reading against its voxel.
  double BackgroundVariance() const;
  // Multiplies every stored sum by f (RecencyWeights rebased).
  void Rescale(double f);
  void CellSums(int64_t ix, int64_t iy, int64_t iz, double* weight,
                double* weighted) const;
  // Index range of voxels a kernel at v_m reaches along an axis.
  void KernelRange(double v_m, double reach_m, int64_t* first,
                   int64_t* last) const;

  KernelDmv3dOptions options_;
  double sigma_z_m_ = 0;
  double confidence_scale_ = 0;
  std::unordered_map<uint64_t, Block> blocks_;
  std::vector<GasReading3d> readings_;
  std::vector<double> ux2_, uy2_, uz2_, fx_, fy_, fz_;  // Add's scratch.
  RecencyWeights recency_;
  double total_scale_ = 0, total_scaled_value_ = 0;
};

// NLPD of test readings under the map (as PredictiveNlpd in 2-D).
Result<double> PredictiveNlpd3d(const KernelDmv3dMap& map,
                                const std::vector<GasReading3d>& test,
                                double variance_floor = 1e-9);

struct GasHotSpot3d {
  double x_m = 0, y_m = 0, z_m = 0;  // The peak voxel's centre.
  double value = 0;
  double confidence = 0;
};

// Suspected sources in 3-D: voxels at least as high as their 26 neighbours
// and above the background, with the 2-D search's rules (HotSpotOptions:
// confidence, separation, count, relative excess, floor, and with
// 'support' the distance to a reading). Cost: the raster, plus the
// support's readings x (distance / cell)^3.
std::vector<GasHotSpot3d> FindHotSpots3d(
    const GasVoxelRaster& raster, const HotSpotOptions& options,
    const std::vector<GasReading3d>* support = nullptr);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GAS_KERNEL_DMV_3D_H_
