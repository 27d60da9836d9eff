#include "mapping/pose/site_frame_fit.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace canary::mapping {
namespace {

bool Finite(const GpsCorrespondence& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.z_m) &&
         std::isfinite(p.east_m) && std::isfinite(p.north_m) &&
         std::isfinite(p.up_m) && std::isfinite(p.horizontal_sigma_m);
}

}  // namespace

void SiteFrameFit::SiteToEnu(double x_m, double y_m, double* east_m_out,
                             double* north_m_out) const {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  *east_m_out = east_m + c * x_m - s * y_m;
  *north_m_out = north_m + s * x_m + c * y_m;
}

Result<SiteFrameFit> FitSiteFrame(std::span<const GpsCorrespondence> pairs,
                                  const SiteFrameFitOptions& options) {
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (!Finite(pairs[i]) || pairs[i].horizontal_sigma_m <= 0) {
      return MakeError("bad_input", "correspondence " + std::to_string(i) +
                                        " has a non-finite value or a "
                                        "non-positive sigma");
    }
  }
  const int n = static_cast<int>(pairs.size());
  if (n < std::max(2, options.min_correspondences)) {
    return MakeError("too_few_fixes",
                     std::to_string(n) + " GPS fixes with a pose, " +
                         std::to_string(options.min_correspondences) +
                         " needed");
  }
  // Unweighted spread of the site positions: does the track pin the
  // heading down at all?
  double mx = 0, my = 0;
  for (const auto& p : pairs) {
    mx += p.x_m;
    my += p.y_m;
  }
  mx /= n;
  my /= n;
  double spread2 = 0;
  for (const auto& p : pairs) {
    spread2 += (p.x_m - mx) * (p.x_m - mx) + (p.y_m - my) * (p.y_m - my);
  }
  const double spread_m = std::sqrt(spread2 / n);
  if (spread_m < options.min_spread_m) {
    return MakeError("too_little_spread",
                     "the fixes spread " + std::to_string(spread_m) + " m, " +
                         std::to_string(options.min_spread_m) +
                         " m needed to fix the heading");
  }

  std::vector<double> robust(n, 1.0);
  SiteFrameFit fit;
  double sum_w = 0, px = 0, py = 0;
  for (int iteration = 0; iteration < std::max(1, options.max_iterations);
       ++iteration) {
    // Weighted centroids, then the closed-form 2-D rotation.
    sum_w = 0;
    px = py = 0;
    double qx = 0, qy = 0, dz = 0;
    for (int i = 0; i < n; ++i) {
      const auto& p = pairs[i];
      const double w =
          robust[i] / (p.horizontal_sigma_m * p.horizontal_sigma_m);
      sum_w += w;
      px += w * p.x_m;
      py += w * p.y_m;
      qx += w * p.east_m;
      qy += w * p.north_m;
      dz += w * (p.up_m - p.z_m);
    }
    px /= sum_w;
    py /= sum_w;
    qx /= sum_w;
    qy /= sum_w;
    double sc = 0, ss = 0;
    for (int i = 0; i < n; ++i) {
      const auto& p = pairs[i];
      const double w =
          robust[i] / (p.horizontal_sigma_m * p.horizontal_sigma_m);
      const double ax = p.x_m - px, ay = p.y_m - py;
      const double bx = p.east_m - qx, by = p.north_m - qy;
      sc += w * (ax * bx + ay * by);
      ss += w * (ax * by - ay * bx);
    }
    const double yaw = std::atan2(ss, sc);
    const double c = std::cos(yaw), s = std::sin(yaw);
    SiteFrameFit next;
    next.yaw_rad = yaw;
    next.east_m = qx - (c * px - s * py);
    next.north_m = qy - (s * px + c * py);
    next.up_m = dz / sum_w;
    const bool converged = iteration > 0 &&
                           std::abs(std::remainder(next.yaw_rad - fit.yaw_rad,
                                                   2 * M_PI)) < 1e-10 &&
                           std::abs(next.east_m - fit.east_m) < 1e-7 &&
                           std::abs(next.north_m - fit.north_m) < 1e-7;
    fit = next;
    // Huber weights from the residuals.
    for (int i = 0; i < n; ++i) {
      const auto& p = pairs[i];
      double e, nn;
      fit.SiteToEnu(p.x_m, p.y_m, &e, &nn);
      const double r =
          std::hypot(p.east_m - e, p.north_m - nn) / p.horizontal_sigma_m;
      robust[i] = r <= options.huber_k ? 1.0 : options.huber_k / r;
    }
    if (converged) break;
  }

  // Residuals and uncertainties at the final weights.
  double sum_r2 = 0, sum_s2 = 0, info_yaw = 0, track_m = 0;
  int downweighted = 0;
  for (int i = 0; i < n; ++i) {
    const auto& p = pairs[i];
    double e, nn;
    fit.SiteToEnu(p.x_m, p.y_m, &e, &nn);
    const double r2 =
        (p.east_m - e) * (p.east_m - e) + (p.north_m - nn) * (p.north_m - nn);
    sum_r2 += r2;
    sum_s2 += p.horizontal_sigma_m * p.horizontal_sigma_m;
    if (robust[i] < 1.0) ++downweighted;
    const double w = robust[i] / (p.horizontal_sigma_m * p.horizontal_sigma_m);
    info_yaw += w * ((p.x_m - px) * (p.x_m - px) + (p.y_m - py) * (p.y_m - py));
    if (i > 0 && pairs[i - 1].track == p.track) {
      track_m += std::hypot(p.x_m - pairs[i - 1].x_m, p.y_m - pairs[i - 1].y_m);
    }
  }
  // Per-axis residual against the fixes' own σ: when the fixes are worse
  // than they claim, the uncertainties grow to match.
  const double scale =
      std::max(1.0, std::sqrt((sum_r2 / 2.0) / std::max(sum_s2, 1e-12)));
  const double independent =
      options.error_correlation_length_m > 0
          ? std::min<double>(n,
                             1.0 + track_m / options.error_correlation_length_m)
          : n;
  const double inflation = std::sqrt(n / independent) * scale;
  fit.yaw_sigma_rad = inflation / std::sqrt(info_yaw);
  const double centroid_var = inflation * inflation / sum_w;
  fit.origin_sigma_m =
      std::sqrt(centroid_var +
                (px * px + py * py) * fit.yaw_sigma_rad * fit.yaw_sigma_rad);
  fit.rms_residual_m = std::sqrt(sum_r2 / n);
  fit.spread_m = spread_m;
  fit.correspondences = n;
  fit.downweighted = downweighted;
  return fit;
}

bool SiteFrameCollector::Add(const GpsCorrespondence& pair) {
  if (!Finite(pair) || pair.horizontal_sigma_m <= 0) return false;
  if (!kept_.empty() &&
      std::hypot(pair.x_m - kept_.back().x_m, pair.y_m - kept_.back().y_m) <
          options_.min_spacing_m) {
    return false;
  }
  kept_.push_back(pair);
  if (static_cast<int>(kept_.size()) > std::max(2, options_.max_kept)) {
    // Every other one, the newest kept: the track stays evenly covered.
    std::vector<GpsCorrespondence> thinned;
    thinned.reserve(kept_.size() / 2 + 1);
    for (size_t i = 0; i < kept_.size(); ++i) {
      if (i % 2 == 0 || i + 1 == kept_.size()) thinned.push_back(kept_[i]);
    }
    kept_ = std::move(thinned);
  }
  return true;
}

}  // namespace canary::mapping
