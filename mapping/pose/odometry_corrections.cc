#include "mapping/pose/odometry_corrections.h"

#include <algorithm>
#include <cmath>

namespace canary::mapping {
OdometryCorrections::OdometryCorrections(OdometryCorrectionOptions options)
    : options_(options) {
  options_.max_samples = std::max<std::size_t>(options_.max_samples, 4);
}

bool OdometryCorrections::Record(double t_s, const Pose2D& correction) {
  if (!std::isfinite(t_s) || !IsFinite(correction)) return false;
  const StampedCorrection s{
      t_s,
      {correction.x_m, correction.y_m, NormalizeAngle(correction.yaw_rad)}};
  if (!samples_.empty()) {
    const StampedCorrection& last = samples_.back();
    if (t_s < last.t_s) return false;
    const double moved_m = std::hypot(correction.x_m - last.correction.x_m,
                                      correction.y_m - last.correction.y_m);
    const double turned_rad =
        std::abs(NormalizeAngle(correction.yaw_rad - last.correction.yaw_rad));
    if (moved_m < options_.min_change_m &&
        turned_rad < options_.min_change_rad) {
      // Not kept, but remembered: if the next change is kept, this one
      // goes in before it, so interpolation never spans a long steady
      // stretch before a jump (the correction in force then was this).
      unkept_ = s;
      return false;
    }
    if (unkept_ && unkept_->t_s > last.t_s && unkept_->t_s < t_s) {
      samples_.push_back(*unkept_);
      new_.push_back(*unkept_);
    }
  }
  unkept_.reset();
  samples_.push_back(s);
  new_.push_back(s);
  if (samples_.size() > options_.max_samples) Thin();
  return true;
}

void OdometryCorrections::Assign(std::vector<StampedCorrection> samples) {
  samples.erase(std::remove_if(samples.begin(), samples.end(),
                               [](const StampedCorrection& s) {
                                 return !std::isfinite(s.t_s) ||
                                        !IsFinite(s.correction);
                               }),
                samples.end());
  std::stable_sort(samples.begin(), samples.end(),
                   [](const StampedCorrection& a, const StampedCorrection& b) {
                     return a.t_s < b.t_s;
                   });
  if (samples.size() > options_.max_samples) {
    samples.erase(samples.begin(), samples.end() - static_cast<std::ptrdiff_t>(
                                                       options_.max_samples));
  }
  samples_ = std::move(samples);
  new_.clear();
  unkept_.reset();
}

std::optional<Pose2D> OdometryCorrections::At(double t_s) const {
  if (samples_.empty() || std::isnan(t_s)) return std::nullopt;
  if (t_s <= samples_.front().t_s) return samples_.front().correction;
  if (t_s >= samples_.back().t_s) return samples_.back().correction;
  const auto it = std::upper_bound(
      samples_.begin(), samples_.end(), t_s,
      [](double t, const StampedCorrection& s) { return t < s.t_s; });
  const StampedCorrection& a = *(it - 1);
  const StampedCorrection& b = *it;
  const double span = b.t_s - a.t_s;
  const double f = span > 0 ? (t_s - a.t_s) / span : 0;
  return Interpolate(a.correction, b.correction, f);
}

std::vector<StampedCorrection> OdometryCorrections::TakeNew() {
  std::vector<StampedCorrection> out;
  out.swap(new_);
  return out;
}

void OdometryCorrections::Thin() {
  // Every second sample of the older half goes; the first stays, so the
  // span held does not shrink.
  const std::size_t half = samples_.size() / 2;
  std::vector<StampedCorrection> kept;
  kept.reserve(samples_.size());
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    if (i < half && i % 2 == 1) continue;
    kept.push_back(samples_[i]);
  }
  samples_ = std::move(kept);
}

}  // namespace canary::mapping
