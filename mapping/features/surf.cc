#include "mapping/features/surf.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>

namespace canary::mapping {
namespace {

constexpr int kLayersPerOctave = 4;

// One scale of the Fast-Hessian pyramid, sampled every step_px pixels.
struct ResponseLayer {
  int filter_px = 0;  // L.
  int step_px = 1;
  int width = 0;  // Samples.
  int height = 0;
  std::vector<float> det;
  std::vector<int8_t> laplacian_sign;

  float At(int row, int col) const {
    return det[static_cast<size_t>(row) * width + col];
  }
};

// Filter side of layer k (0..3) of octave o (0-based): 9, 15, 21, 27; 15,
// 27, 39, 51; 27, 51, 75, 99; ... the paper's layout.
int FilterSide(int octave, int layer) {
  return 3 * ((2 << octave) * (layer + 1) + 1);
}

// Box sum over columns [x0, x1) between table rows r0 and r1 (modular).
inline float Span(const uint32_t* r0, const uint32_t* r1, int x0, int x1) {
  return static_cast<float>(r1[x1] - r1[x0] - r0[x1] + r0[x0]);
}

// det and Laplacian for every sample where the filter fits; 0 elsewhere.
// Filter of side L, lobe l = L / 3, half = (L - 1) / 2, centred on (c, r):
//   Dxx: +1 over columns [c - half, c + half], rows [r - l + 1, r + l - 1],
//        -3 over its middle l columns (so +1 -2 +1);
//   Dyy: the same transposed;
//   Dxy: four l x l boxes diagonal to the centre, a pixel apart, +1 on the
//        top-left and bottom-right, -1 on the others.
void ComputeLayer(const IntegralImage& ii, ResponseLayer* layer) {
  const int side = layer->filter_px;
  const int lobe = side / 3;
  const int half = (side - 1) / 2;
  const int mid = lobe / 2;
  const int step = layer->step_px;
  const float inv_area = 1.f / static_cast<float>(side * side);
  layer->width = (ii.width() + step - 1) / step;
  layer->height = (ii.height() + step - 1) / step;
  layer->det.assign(static_cast<size_t>(layer->width) * layer->height, 0.f);
  layer->laplacian_sign.assign(layer->det.size(), 0);
  // The filter covers [c - half, c + half] in both directions.
  const int first = (half + step - 1) / step;
  const int last_col = (ii.width() - 1 - half) / step;
  const int last_row = (ii.height() - 1 - half) / step;
  for (int row = first; row <= last_row; ++row) {
    const int r = row * step;
    // Table rows bounding the boxes (a box over rows [y0, y1) needs table
    // rows y0 and y1).
    const uint32_t* xx_top = ii.Row(r - lobe + 1);
    const uint32_t* xx_bottom = ii.Row(r + lobe);
    const uint32_t* yy_top = ii.Row(r - half);
    const uint32_t* yy_mid_top = ii.Row(r - mid);
    const uint32_t* yy_mid_bottom = ii.Row(r + mid + 1);
    const uint32_t* yy_bottom = ii.Row(r + half + 1);
    const uint32_t* xy_top = ii.Row(r - lobe);
    const uint32_t* xy_centre_top = ii.Row(r);
    const uint32_t* xy_centre_bottom = ii.Row(r + 1);
    const uint32_t* xy_bottom = ii.Row(r + lobe + 1);
    float* det = &layer->det[static_cast<size_t>(row) * layer->width];
    int8_t* sign =
        &layer->laplacian_sign[static_cast<size_t>(row) * layer->width];
    for (int col = first; col <= last_col; ++col) {
      const int c = col * step;
      const float dxx = Span(xx_top, xx_bottom, c - half, c + half + 1) -
                        3.f * Span(xx_top, xx_bottom, c - mid, c + mid + 1);
      const float dyy =
          Span(yy_top, yy_bottom, c - lobe + 1, c + lobe) -
          3.f * Span(yy_mid_top, yy_mid_bottom, c - lobe + 1, c + lobe);
      const float dxy = Span(xy_top, xy_centre_top, c + 1, c + lobe + 1) +
                        Span(xy_centre_bottom, xy_bottom, c - lobe, c) -
                        Span(xy_top, xy_centre_top, c - lobe, c) -
                        Span(xy_centre_bottom, xy_bottom, c + 1, c + lobe + 1);
      const float nxx = dxx * inv_area, nyy = dyy * inv_area,
                  nxy = dxy * inv_area;
      det[col] = nxx * nyy - 0.81f * nxy * nxy;
      sign[col] = nxx + nyy >= 0 ? 1 : -1;
    }
  }
}

bool IsStrictMaximum(const std::array<const ResponseLayer*, 3>& layers, int row,
                     int col, float value) {
  for (int l = 0; l < 3; ++l) {
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if (l == 1 && dr == 0 && dc == 0) continue;
        if (layers[l]->At(row + dr, col + dc) >= value) return false;
      }
    }
  }
  return true;
}

// Haar wavelet responses (right minus left, bottom minus top) of side
// `size` (even) centred on pixel (x, y); clipped at the image border.
inline void Haar(const IntegralImage& ii, int x, int y, int size, float* dx,
                 float* dy) {
  const int h = size / 2;
  if (x - h >= 0 && y - h >= 0 && x + h <= ii.width() && y + h <= ii.height()) {
    *dx = ii.UncheckedBoxSum(x, y - h, x + h, y + h) -
          ii.UncheckedBoxSum(x - h, y - h, x, y + h);
    *dy = ii.UncheckedBoxSum(x - h, y, x + h, y + h) -
          ii.UncheckedBoxSum(x - h, y - h, x + h, y);
    return;
  }
  *dx = ii.BoxSum(x, y - h, x + h, y + h) - ii.BoxSum(x - h, y - h, x, y + h);
  *dy = ii.BoxSum(x - h, y, x + h, y + h) - ii.BoxSum(x - h, y - h, x + h, y);
}

inline int EvenHaarSide(double side) {
  return std::max(2, 2 * static_cast<int>(std::lround(side / 2)));
}

double ScaleOf(const Keypoint& keypoint) { return 1.2 * keypoint.size_px / 9; }

}  // namespace

std::vector<Keypoint> DetectSurfKeypoints(const IntegralImage& image,
                                          const SurfOptions& options) {
  std::vector<Keypoint> keypoints;
  if (image.width() <= 0 || image.height() <= 0) return keypoints;
  const int octaves = std::clamp(options.octaves, 1, 8);
  const int step0 = std::clamp(options.initial_step_px, 1, 8);
  const float threshold = static_cast<float>(options.hessian_threshold);
  std::array<ResponseLayer, kLayersPerOctave> layers;
  for (int octave = 0; octave < octaves; ++octave) {
    const int step = step0 << octave;
    // The largest filter must fit, with a sample to spare on each side for
    // the neighbours.
    if (FilterSide(octave, kLayersPerOctave - 1) + 2 * step >
        std::min(image.width(), image.height())) {
      break;
    }
    for (int k = 0; k < kLayersPerOctave; ++k) {
      layers[k].filter_px = FilterSide(octave, k);
      layers[k].step_px = step;
      ComputeLayer(image, &layers[k]);
    }
    const int layer_step_px = FilterSide(octave, 1) - FilterSide(octave, 0);
    // Samples where the largest layer's filter fits around every neighbour.
    const int half_max = (FilterSide(octave, kLayersPerOctave - 1) - 1) / 2;
    const int first = (half_max + step - 1) / step + 1;
    const int last_col = (image.width() - 1 - half_max) / step - 1;
    const int last_row = (image.height() - 1 - half_max) / step - 1;
    for (int k = 1; k + 1 < kLayersPerOctave; ++k) {
      const std::array<const ResponseLayer*, 3> around = {
          &layers[k - 1], &layers[k], &layers[k + 1]};
      const ResponseLayer& mid = layers[k];
      for (int row = first; row <= last_row; ++row) {
        for (int col = first; col <= last_col; ++col) {
          const float v = mid.At(row, col);
          if (!(v > threshold) || !IsStrictMaximum(around, row, col, v)) {
            continue;
          }
          // Quadratic fit in (x, y, layer), units of samples.
          auto at = [&](int l, int dr, int dc) {
            return static_cast<double>(around[l]->At(row + dr, col + dc));
          };
          const Eigen::Vector3d g((at(1, 0, 1) - at(1, 0, -1)) / 2,
                                  (at(1, 1, 0) - at(1, -1, 0)) / 2,
                                  (at(2, 0, 0) - at(0, 0, 0)) / 2);
          Eigen::Matrix3d h;
          h(0, 0) = at(1, 0, 1) + at(1, 0, -1) - 2 * v;
          h(1, 1) = at(1, 1, 0) + at(1, -1, 0) - 2 * v;
          h(2, 2) = at(2, 0, 0) + at(0, 0, 0) - 2 * v;
          h(0, 1) = h(1, 0) =
              (at(1, 1, 1) - at(1, 1, -1) - at(1, -1, 1) + at(1, -1, -1)) / 4;
          h(0, 2) = h(2, 0) =
              (at(2, 0, 1) - at(2, 0, -1) - at(0, 0, 1) + at(0, 0, -1)) / 4;
          h(1, 2) = h(2, 1) =
              (at(2, 1, 0) - at(2, -1, 0) - at(0, 1, 0) + at(0, -1, 0)) / 4;
          Eigen::Matrix3d h_inverse;
          bool invertible = false;
          h.computeInverseWithCheck(h_inverse, invertible, 1e-12);
          if (!invertible) continue;
          const Eigen::Vector3d offset = -h_inverse * g;
          if (!offset.allFinite() ||
              offset.cwiseAbs().maxCoeff() > options.max_refinement_offset) {
            continue;
          }
          Keypoint kp;
          kp.x_px = (col + offset.x()) * step;
          kp.y_px = (row + offset.y()) * step;
          kp.size_px = mid.filter_px + offset.z() * layer_step_px;
          kp.response = v + 0.5 * g.dot(offset);
          kp.laplacian_sign =
              mid.laplacian_sign[static_cast<size_t>(row) * mid.width + col];
          kp.octave = octave;
          keypoints.push_back(kp);
        }
      }
    }
  }
  if (options.max_keypoints > 0 &&
      keypoints.size() > static_cast<size_t>(options.max_keypoints)) {
    std::nth_element(keypoints.begin(),
                     keypoints.begin() + options.max_keypoints, keypoints.end(),
                     [](const Keypoint& a, const Keypoint& b) {
                       return a.response > b.response;
                     });
    keypoints.resize(options.max_keypoints);
  }
  return keypoints;
}

double SurfOrientationDeg(const IntegralImage& image, const Keypoint& keypoint,
                          const SurfOptions& options) {
  constexpr int kBins = 72;        // 5 degrees each.
  constexpr int kWindowBins = 12;  // 60 degrees.
  const double s = ScaleOf(keypoint);
  const int haar = EvenHaarSide(4 * s);
  const double inv_two_sigma2 =
      1.0 / (2 * options.orientation_sigma_s * options.orientation_sigma_s);
  std::array<double, kBins> bin_x{}, bin_y{};
  for (int i = -6; i <= 6; ++i) {
    for (int j = -6; j <= 6; ++j) {
      if (i * i + j * j >= 36) continue;
      const int x = static_cast<int>(std::lround(keypoint.x_px + i * s));
      const int y = static_cast<int>(std::lround(keypoint.y_px + j * s));
      float dx = 0, dy = 0;
      Haar(image, x, y, haar, &dx, &dy);
      if (dx == 0 && dy == 0) continue;
      const double w = std::exp(-(i * i + j * j) * inv_two_sigma2);
      double angle = std::atan2(dy, dx);
      if (angle < 0) angle += 2 * std::numbers::pi;
      const int bin = std::min(
          kBins - 1, static_cast<int>(angle / (2 * std::numbers::pi) * kBins));
      bin_x[bin] += w * dx;
      bin_y[bin] += w * dy;
    }
  }
  double sum_x = 0, sum_y = 0;
  for (int b = 0; b < kWindowBins; ++b) {
    sum_x += bin_x[b];
    sum_y += bin_y[b];
  }
  double best_x = sum_x, best_y = sum_y;
  double best = sum_x * sum_x + sum_y * sum_y;
  for (int start = 1; start < kBins; ++start) {
    const int out = start - 1, in = (start + kWindowBins - 1) % kBins;
    sum_x += bin_x[in] - bin_x[out];
    sum_y += bin_y[in] - bin_y[out];
    const double norm = sum_x * sum_x + sum_y * sum_y;
    if (norm > best) {
      best = norm;
      best_x = sum_x;
      best_y = sum_y;
    }
  }
  if (best <= 0) return 0;
  double deg = std::atan2(best_y, best_x) * 180 / std::numbers::pi;
  if (deg < 0) deg += 360;
  return deg >= 360 ? 0 : deg;
}

void SurfDescriptor(const IntegralImage& image, const Keypoint& keypoint,
                    bool upright, float out[64]) {
  // Gaussian of sigma 3.3 s over the 20 x 20 samples, in units of s.
  static const std::array<float, 400> kWeights = [] {
    std::array<float, 400> w{};
    for (int i = 0; i < 20; ++i) {
      for (int j = 0; j < 20; ++j) {
        const double u = i - 9.5, v = j - 9.5;
        w[i * 20 + j] =
            static_cast<float>(std::exp(-(u * u + v * v) / (2 * 3.3 * 3.3)));
      }
    }
    return w;
  }();
  const double s = ScaleOf(keypoint);
  const int haar = EvenHaarSide(2 * s);
  const double angle =
      upright ? 0.0 : keypoint.angle_deg * std::numbers::pi / 180;
  const double co = std::cos(angle), si = std::sin(angle);
  std::fill(out, out + 64, 0.f);
  // i runs along the keypoint's x axis (its orientation), j across it.
  for (int j = 0; j < 20; ++j) {
    const double v = (j - 9.5) * s;
    for (int i = 0; i < 20; ++i) {
      const double u = (i - 9.5) * s;
      const int x =
          static_cast<int>(std::lround(keypoint.x_px + co * u - si * v));
      const int y =
          static_cast<int>(std::lround(keypoint.y_px + si * u + co * v));
      float gx = 0, gy = 0;
      Haar(image, x, y, haar, &gx, &gy);
      const float w = kWeights[i * 20 + j];
      const float du = w * static_cast<float>(co * gx + si * gy);
      const float dv = w * static_cast<float>(-si * gx + co * gy);
      float* cell = out + ((j / 5) * 4 + i / 5) * 4;
      cell[0] += du;
      cell[1] += dv;
      cell[2] += std::abs(du);
      cell[3] += std::abs(dv);
    }
  }
  double norm2 = 0;
  for (int k = 0; k < 64; ++k) norm2 += static_cast<double>(out[k]) * out[k];
  if (norm2 <= 0) return;
  const float inv = static_cast<float>(1 / std::sqrt(norm2));
  for (int k = 0; k < 64; ++k) out[k] *= inv;
}

FeatureSet SurfExtractor::Extract(const IntegralImage& image) const {
  FeatureSet set;
  set.kind = DescriptorKind::kFloatL2;
  set.descriptor_length = 64;
  set.keypoints = DetectSurfKeypoints(image, options_);
  set.float_descriptors.resize(set.keypoints.size() * 64);
  for (size_t i = 0; i < set.keypoints.size(); ++i) {
    Keypoint& kp = set.keypoints[i];
    kp.angle_deg =
        options_.upright ? 0 : SurfOrientationDeg(image, kp, options_);
    SurfDescriptor(image, kp, options_.upright, &set.float_descriptors[i * 64]);
  }
  return set;
}

Result<FeatureSet> SurfExtractor::Extract(const GrayImage& image) const {
  if (!image.Valid()) {
    return MakeError("bad_image",
                     "the image is empty or its size does not "
                     "match its pixels");
  }
  if (image.width > options_.max_side_px ||
      image.height > options_.max_side_px) {
    return MakeError("image_too_large",
                     "the image is " + std::to_string(image.width) + " x " +
                         std::to_string(image.height) + " px; at most " +
                         std::to_string(options_.max_side_px) +
                         " px a side is accepted");
  }
  return Extract(IntegralImage(image));
}

}  // namespace canary::mapping
