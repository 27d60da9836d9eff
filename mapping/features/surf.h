// SURF, "Speeded-Up Robust Features" (Bay, Ess, Tuytelaars & Van Gool, CVIU
// 110(3), 2008), the detector and descriptor of the papers' visual map
// (../shared/seeds/). Debian's OpenCV has no SURF (xfeatures2d is stripped
// for patent reasons), so Canary has its own:
//  - an integral image; the Fast-Hessian detector: box-filter approximations
//    of the Gaussian second derivatives Dxx, Dyy, Dxy at filter sizes
//    L = 9, 15, 21, 27 (octave 1), 15, 27, 39, 51 (octave 2), 27, 51, 75, 99,
//    ... each normalised by its area; det = Dxx Dyy - (0.9 Dxy)^2; a 9 x 9
//    filter is a Gaussian of sigma 1.2, so scale s = 1.2 L / 9;
//  - maxima by 3 x 3 x 3 non-maximum suppression over position and scale,
//    refined by a quadratic fit in x, y and scale (Brown & Lowe 2002);
//  - the orientation: Haar wavelet responses of side 4s at step s in a circle
//    of radius 6s, Gaussian weighted, summed in a sliding 60 degree window;
//    the longest sum wins;
//  - the descriptor: a 20s square aligned to the orientation, 4 x 4
//    subregions of 5 x 5 samples of Haar responses (side 2s, Gaussian of
//    3.3s), each giving (sum dx, sum dy, sum |dx|, sum |dy|): 64 numbers,
//    scaled to unit length;
//  - U-SURF (upright): the same without orientation, for a camera that does
//    not roll (a ground robot), faster and more distinctive;
//  - the sign of the Laplacian (Dxx + Dyy) kept per point, so matching can
//    skip pairs of opposite contrast.
// Frames: image pixels (gray_image.h). No threads, no allocation per pixel;
// cost is O(pixels) for the detector and O(keypoints) for the rest.
#ifndef CANARY_MAPPING_FEATURES_SURF_H_
#define CANARY_MAPPING_FEATURES_SURF_H_

#include <string>
#include <vector>

#include "common/result.h"
#include "mapping/features/feature_extractor.h"
#include "mapping/features/gray_image.h"
#include "mapping/features/integral_image.h"

namespace canary::mapping {

struct SurfOptions {
  // On det of area-normalised box responses of a 0..255 image: 40 gives
  // about as many points as OpenCV contrib's SURF at its 400 (about 2000 on
  // a 640 x 480 view of graf).
  double hessian_threshold = 40;
  int octaves = 4;  // 9..27, 15..51, 27..99, 51..195.
  // Sampling step of the first octave in pixels, doubled each octave. The
  // paper's 2 halves the detector's cost, but loses 2-4 points of
  // repeatability on the Oxford sequences (docs/BENCHMARKS.md).
  int initial_step_px = 1;
  bool upright = false;  // U-SURF.
  // Keep at most this many points, the strongest (0: all).
  int max_keypoints = 0;
  // A maximum whose refined position moves more than this (in samples, in
  // any of x, y, scale) is dropped as unstable.
  double max_refinement_offset = 1.0;
  // Gaussian weight of the orientation samples, in units of s (the paper's
  // 2; OpenCV and OpenSURF use 2.5).
  double orientation_sigma_s = 2.0;
  // Images larger than this (either side) are refused.
  int max_side_px = 16384;
};

// The keypoints of the Fast-Hessian detector: position, size_px = L (the
// filter side; scale s = 1.2 L / 9, the paper's), response = det,
// laplacian_sign, octave; angle 0 (orientation is the descriptor's step).
// On a Gaussian blob of standard deviation sigma the response peaks at
// s = 0.73 sigma, not at sigma as the Gaussian's would: the 9 x 9 filter's
// lobes change sign at +-1.5 px, where a sigma-1.2 Gaussian derivative
// does at +-1.2, so the box is a wider Gaussian than its label. Every
// scale is off by the same factor, so matching across scales is not
// affected.
std::vector<Keypoint> DetectSurfKeypoints(const IntegralImage& image,
                                          const SurfOptions& options = {});

// The dominant orientation (degrees, feature_extractor.h's convention) of a
// point of scale s = 1.2 size_px / 9. O(1): 109 samples.
double SurfOrientationDeg(const IntegralImage& image, const Keypoint& keypoint,
                          const SurfOptions& options = {});

// 64 floats of unit length for the keypoint at its angle_deg (upright: the
// angle is ignored and taken as 0). O(1): 400 samples.
void SurfDescriptor(const IntegralImage& image, const Keypoint& keypoint,
                    bool upright, float out[64]);

// The whole chain behind the FeatureExtractor interface: "surf" or "usurf"
// (options.upright).
class SurfExtractor : public FeatureExtractor {
 public:
  explicit SurfExtractor(SurfOptions options = {}) : options_(options) {}
  std::string Name() const override {
    return options_.upright ? "usurf" : "surf";
  }
  Result<FeatureSet> Extract(const GrayImage& image) const override;
  // For a caller that has the integral image already.
  FeatureSet Extract(const IntegralImage& image) const;

 private:
  SurfOptions options_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_SURF_H_
