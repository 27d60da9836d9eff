#include "mapping/features/surf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "mapping/features/feature_matching.h"
#include "mapping/features/integral_image.h"
#include "mapping/features/opencv_gray_image.h"

namespace canary::mapping {
namespace {

GrayImage FromMat(const cv::Mat& mat) { return GrayImageFromMat(mat); }
cv::Mat ToMat(const GrayImage& image) { return MatFromGrayImage(image); }

// A Gaussian blob of standard deviation sigma_px on a flat background.
GrayImage Blob(int size, double cx, double cy, double sigma_px, bool bright) {
  GrayImage image(size, size);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double g = std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) /
                                (2 * sigma_px * sigma_px));
      const double v = bright ? 40 + 180 * g : 220 - 180 * g;
      image.at(x, y) = static_cast<uint8_t>(std::lround(v));
    }
  }
  return image;
}

// Seeded smooth random texture: blobs of many sizes and contrasts.
GrayImage Texture(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  cv::Mat acc(height, width, CV_32F, cv::Scalar(128));
  for (int i = 0; i < 400; ++i) {
    const double r = 2 + 14 * u(rng) * u(rng);
    const cv::Point c(static_cast<int>(u(rng) * width),
                      static_cast<int>(u(rng) * height));
    const double value = u(rng) < 0.5 ? 40 : 220;
    if (u(rng) < 0.5) {
      cv::circle(acc, c, static_cast<int>(r), cv::Scalar(value), cv::FILLED,
                 cv::LINE_AA);
    } else {
      const cv::Point d(static_cast<int>(r * (u(rng) + 0.5)),
                        static_cast<int>(r * (u(rng) + 0.5)));
      cv::rectangle(acc, c - d, c + d, cv::Scalar(value), cv::FILLED,
                    cv::LINE_AA);
    }
  }
  cv::GaussianBlur(acc, acc, cv::Size(0, 0), 1.0);
  cv::Mat out;
  acc.convertTo(out, CV_8U);
  return FromMat(out);
}

const Keypoint* Strongest(const std::vector<Keypoint>& keypoints) {
  const Keypoint* best = nullptr;
  for (const Keypoint& k : keypoints) {
    if (!best || k.response > best->response) best = &k;
  }
  return best;
}

TEST(IntegralImageTest, BoxSumsMatchBruteForceAndClipAtTheBorder) {
  std::mt19937 rng(7);
  GrayImage image(37, 23);
  for (uint8_t& p : image.pixels) p = static_cast<uint8_t>(rng() % 256);
  const IntegralImage ii(image);
  auto brute = [&](int x0, int y0, int x1, int y1) {
    double sum = 0;
    for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y) {
      for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) {
        sum += image.at(x, y);
      }
    }
    return sum;
  };
  std::uniform_int_distribution<int> coord(-10, 45);
  for (int trial = 0; trial < 500; ++trial) {
    const int x0 = coord(rng), y0 = coord(rng);
    const int x1 = x0 + coord(rng) + 10, y1 = y0 + coord(rng) + 10;
    EXPECT_EQ(ii.BoxSum(x0, y0, x1, y1), brute(x0, y0, x1, y1))
        << x0 << "," << y0 << " " << x1 << "," << y1;
  }
  EXPECT_EQ(ii.BoxSum(0, 0, 37, 23), brute(0, 0, 37, 23));
}

TEST(IntegralImageTest, AnInvalidImageGivesAnEmptyTable) {
  GrayImage broken(10, 10);
  broken.pixels.resize(5);
  const IntegralImage ii(broken);
  EXPECT_EQ(ii.width(), 0);
  EXPECT_EQ(ii.BoxSum(0, 0, 10, 10), 0.f);
}

// The detector finds a Gaussian blob at its centre, with the sign of its
// contrast, at a scale proportional to its sigma: s = 0.73 sigma (surf.h),
// the same factor at every size.
TEST(SurfDetectorTest, FindsABlobAtItsPositionAndScale) {
  double min_ratio = 1e9, max_ratio = 0;
  for (double sigma : {2.5, 4.0, 6.0, 10.0}) {
    for (bool bright : {true, false}) {
      const double cx = 100.3, cy = 97.6;
      const GrayImage image = Blob(200, cx, cy, sigma, bright);
      SurfOptions options;
      options.initial_step_px = 1;
      const std::vector<Keypoint> keypoints =
          DetectSurfKeypoints(IntegralImage(image), options);
      const Keypoint* best = Strongest(keypoints);
      ASSERT_NE(best, nullptr) << "sigma " << sigma;
      const double scale = 1.2 * best->size_px / 9;
      EXPECT_NEAR(best->x_px, cx, 0.5 + 0.1 * sigma) << "sigma " << sigma;
      EXPECT_NEAR(best->y_px, cy, 0.5 + 0.1 * sigma) << "sigma " << sigma;
      EXPECT_NEAR(scale / sigma, 0.73, 0.06) << "sigma " << sigma;
      min_ratio = std::min(min_ratio, scale / sigma);
      max_ratio = std::max(max_ratio, scale / sigma);
      EXPECT_EQ(best->laplacian_sign, bright ? -1 : 1) << "sigma " << sigma;
    }
  }
  EXPECT_LT(max_ratio / min_ratio, 1.12);
}

TEST(SurfDetectorTest, AFlatImageHasNoKeypointsAndTheThresholdCuts) {
  EXPECT_TRUE(
      DetectSurfKeypoints(IntegralImage(GrayImage(120, 90, 128))).empty());
  const GrayImage texture = Texture(320, 240, 3);
  SurfOptions low, high;
  low.hessian_threshold = 10;
  high.hessian_threshold = 400;
  const size_t n_low = DetectSurfKeypoints(IntegralImage(texture), low).size();
  const size_t n_high =
      DetectSurfKeypoints(IntegralImage(texture), high).size();
  EXPECT_GT(n_low, n_high);
  EXPECT_GT(n_high, 0u);
  SurfOptions capped = low;
  capped.max_keypoints = 25;
  EXPECT_EQ(DetectSurfKeypoints(IntegralImage(texture), capped).size(), 25u);
}

TEST(SurfExtractorTest, BadImagesAreErrorsNotCrashes) {
  const SurfExtractor surf;
  GrayImage broken(10, 10);
  broken.pixels.clear();
  const auto empty = surf.Extract(broken);
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().code, "bad_image");
  SurfOptions small;
  small.max_side_px = 100;
  const auto large = SurfExtractor(small).Extract(GrayImage(101, 50));
  ASSERT_FALSE(large);
  EXPECT_EQ(large.error().code, "image_too_large");
  // Smaller than the smallest octave: no features, no error.
  const auto tiny = surf.Extract(GrayImage(12, 12, 100));
  ASSERT_TRUE(tiny);
  EXPECT_EQ(tiny->size(), 0u);
}

TEST(SurfDescriptorTest, DescriptorsHaveUnitLength) {
  const auto set = SurfExtractor().Extract(Texture(320, 240, 5));
  ASSERT_TRUE(set);
  ASSERT_GT(set->size(), 50u);
  for (size_t i = 0; i < set->size(); ++i) {
    double norm2 = 0;
    for (int k = 0; k < 64; ++k)
      norm2 += set->FloatRow(i)[k] * set->FloatRow(i)[k];
    EXPECT_NEAR(norm2, 1.0, 1e-4);
  }
}

// Matches of `a` in `b` whose positions agree with the known motion.
struct MatchCheck {
  size_t matches = 0, correct = 0, repeated = 0;
};

MatchCheck CheckRotation(const FeatureSet& a, const FeatureSet& b,
                         const cv::Mat& a_to_b, double tolerance_px) {
  MatchCheck check;
  auto map = [&](const Keypoint& k) {
    return cv::Point2d(
        a_to_b.at<double>(0, 0) * k.x_px + a_to_b.at<double>(0, 1) * k.y_px +
            a_to_b.at<double>(0, 2),
        a_to_b.at<double>(1, 0) * k.x_px + a_to_b.at<double>(1, 1) * k.y_px +
            a_to_b.at<double>(1, 2));
  };
  for (const Keypoint& k : a.keypoints) {
    const cv::Point2d p = map(k);
    for (const Keypoint& q : b.keypoints) {
      if (std::hypot(q.x_px - p.x, q.y_px - p.y) < tolerance_px) {
        ++check.repeated;
        break;
      }
    }
  }
  MatchOptions options;
  options.max_ratio = 0.8;
  for (const DescriptorMatch& m : MatchDescriptors(a, b, options)) {
    ++check.matches;
    const cv::Point2d p = map(a.keypoints[m.query]);
    const Keypoint& q = b.keypoints[m.train];
    if (std::hypot(q.x_px - p.x, q.y_px - p.y) < tolerance_px) ++check.correct;
  }
  return check;
}

// Rotated about its centre, the texture gives the same points, orientations
// that turn with it, and descriptors that still match; U-SURF's do not.
TEST(SurfDescriptorTest, RotationInvariance) {
  const GrayImage image = Texture(400, 400, 11);
  const cv::Mat mat = ToMat(image);
  for (double degrees : {30.0, 90.0, 135.0}) {
    // cv's angle is counter-clockwise on screen.
    const cv::Mat rotation =
        cv::getRotationMatrix2D(cv::Point2f(199.5f, 199.5f), degrees, 1.0);
    cv::Mat rotated;
    cv::warpAffine(mat, rotated, rotation, mat.size(), cv::INTER_LINEAR,
                   cv::BORDER_REPLICATE);
    const GrayImage turned = FromMat(rotated);
    SurfOptions surf_options;
    const auto a = SurfExtractor(surf_options).Extract(image);
    const auto b = SurfExtractor(surf_options).Extract(turned);
    ASSERT_TRUE(a && b);
    const MatchCheck surf = CheckRotation(*a, *b, rotation, 2.5);
    SurfOptions upright = surf_options;
    upright.upright = true;
    const auto ua = SurfExtractor(upright).Extract(image);
    const auto ub = SurfExtractor(upright).Extract(turned);
    const MatchCheck usurf = CheckRotation(*ua, *ub, rotation, 2.5);
    SCOPED_TRACE(degrees);
    EXPECT_GT(surf.repeated, a->size() / 2) << a->size();
    // Most repeated points are matched, and nearly all matches are right.
    EXPECT_GT(surf.correct, surf.repeated * 2 / 5)
        << surf.correct << " of " << surf.matches << ", " << surf.repeated
        << " repeated";
    EXPECT_GT(surf.correct, surf.matches * 4 / 5);
    EXPECT_GT(surf.correct, 3 * usurf.correct + 10) << usurf.correct;

    // The orientation turns with the image: cv's counter-clockwise rotation
    // is a clockwise change in feature_extractor.h's convention... that is,
    // angle_b = angle_a - degrees.
    int agree = 0, compared = 0;
    for (const DescriptorMatch& m : MatchDescriptors(*a, *b)) {
      const double expected =
          std::fmod(a->keypoints[m.query].angle_deg - degrees + 720, 360);
      double diff = std::abs(b->keypoints[m.train].angle_deg - expected);
      diff = std::min(diff, 360 - diff);
      ++compared;
      agree += diff < 10;
    }
    EXPECT_GT(agree, compared * 3 / 4) << agree << " of " << compared;
  }
}

TEST(SurfDescriptorTest, UprightIsTheDescriptorAtAngleZero) {
  const GrayImage image = Texture(200, 200, 2);
  const IntegralImage ii(image);
  Keypoint k;
  k.x_px = 100;
  k.y_px = 90;
  k.size_px = 21;
  k.angle_deg = 0;
  float rotated[64], upright[64];
  SurfDescriptor(ii, k, false, rotated);
  k.angle_deg = 77;
  SurfDescriptor(ii, k, true, upright);
  for (int i = 0; i < 64; ++i) EXPECT_FLOAT_EQ(rotated[i], upright[i]);
}

}  // namespace
}  // namespace canary::mapping
