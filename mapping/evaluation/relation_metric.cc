#include "mapping/evaluation/relation_metric.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

namespace canary::mapping {

namespace {

bool ParseDouble(std::string_view field, double* out) {
  const auto* end = field.data() + field.size();
  const auto r = std::from_chars(field.data(), end, *out);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(*out);
}

std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

class Accumulator {
 public:
  void Add(double v) {
    sum_ += v;
    sum_sq_ += v * v;
    max_ = std::max(max_, v);
    n_++;
  }
  ErrorStats Stats() const {
    if (n_ == 0) return {};
    const double mean = sum_ / static_cast<double>(n_);
    const double var =
        std::max(0.0, sum_sq_ / static_cast<double>(n_) - mean * mean);
    return {mean, std::sqrt(var), max_};
  }

 private:
  double sum_ = 0, sum_sq_ = 0, max_ = 0;
  std::size_t n_ = 0;
};

// The trajectory pose nearest to 't' within 'tolerance_s'.
const Pose2D* PoseAt(const std::vector<StampedPose>& trajectory, double t,
                     double tolerance_s) {
  auto it = std::lower_bound(
      trajectory.begin(), trajectory.end(), t,
      [](const StampedPose& p, double time) { return p.t_s < time; });
  const StampedPose* best = nullptr;
  if (it != trajectory.end()) best = &*it;
  if (it != trajectory.begin()) {
    const StampedPose* before = &*std::prev(it);
    if (best == nullptr || t - before->t_s < best->t_s - t) best = before;
  }
  if (best == nullptr || std::abs(best->t_s - t) > tolerance_s) return nullptr;
  return &best->pose;
}

}  // namespace

Result<std::vector<Relation>> ParseRelations(std::string_view text) {
  std::vector<Relation> out;
  std::size_t line_no = 0;
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text =
        nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto f = Fields(line);
    if (f.empty() || f[0][0] == '#') continue;
    double v[8];
    bool ok = f.size() == 8;
    for (std::size_t i = 0; ok && i < 8; ++i) ok = ParseDouble(f[i], &v[i]);
    if (!ok) {
      return MakeError("bad_relation",
                       "line " + std::to_string(line_no) +
                           ": want 't1 t2 x y z roll pitch yaw' (8 numbers)");
    }
    out.push_back({v[0], v[1], {v[2], v[3], v[7]}});
  }
  return out;
}

RelationScore ScoreRelations(const std::vector<StampedPose>& trajectory,
                             const std::vector<Relation>& relations,
                             double tolerance_s) {
  RelationScore score;
  Accumulator trans, rot, trans_sq, rot_sq;
  for (const Relation& r : relations) {
    const Pose2D* a = PoseAt(trajectory, r.t1_s, tolerance_s);
    const Pose2D* b = PoseAt(trajectory, r.t2_s, tolerance_s);
    if (a == nullptr || b == nullptr) {
      score.unmatched++;
      continue;
    }
    const Pose2D estimated = Compose(Inverse(*a), *b);
    const Pose2D error = Compose(Inverse(r.second_in_first), estimated);
    const double t = std::hypot(error.x_m, error.y_m);
    const double deg = std::abs(NormalizeAngle(error.yaw_rad)) * 180.0 / M_PI;
    trans.Add(t);
    rot.Add(deg);
    trans_sq.Add(t * t);
    rot_sq.Add(deg * deg);
    score.relations++;
  }
  score.translation_m = trans.Stats();
  score.rotation_deg = rot.Stats();
  score.translation_sq_m2 = trans_sq.Stats();
  score.rotation_sq_deg2 = rot_sq.Stats();
  return score;
}

}  // namespace canary::mapping
