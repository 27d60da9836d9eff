#include "mapping/features/camera_calibration.h"

#include <Eigen/Dense>
#include <cmath>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace canary::mapping {
namespace {

// Text with '#' comments removed.
std::string StripComments(std::istream& in) {
  std::string out, line;
  while (std::getline(in, line)) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    out += line;
    out += '\n';
  }
  return out;
}

// Position just after "key:" at the start of a line (any indentation),
// searching from `from`; npos if absent.
size_t FindKey(const std::string& text, const std::string& key,
               size_t from = 0) {
  const std::string needle = key + ":";
  for (size_t pos = text.find(needle, from); pos != std::string::npos;
       pos = text.find(needle, pos + 1)) {
    size_t line_start = text.rfind('\n', pos);
    line_start = line_start == std::string::npos ? 0 : line_start + 1;
    if (text.find_first_not_of(" \t", line_start) == pos) {
      return pos + needle.size();
    }
  }
  return std::string::npos;
}

Result<std::vector<double>> NumberList(const std::string& text,
                                       const std::string& key, size_t count,
                                       size_t from = 0) {
  const size_t at = FindKey(text, key, from);
  if (at == std::string::npos) {
    return MakeError("bad_calibration", "'" + key + "' is missing");
  }
  const size_t open = text.find('[', at), close = text.find(']', at);
  if (open == std::string::npos || close == std::string::npos || close < open) {
    return MakeError("bad_calibration", "'" + key + "' is not a [list]");
  }
  std::string body = text.substr(open + 1, close - open - 1);
  for (char& c : body) {
    if (c == ',') c = ' ';
  }
  std::istringstream in(body);
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    try {
      size_t used = 0;
      const double v = std::stod(token, &used);
      if (used != token.size() || !std::isfinite(v)) throw std::exception();
      values.push_back(v);
    } catch (const std::exception&) {
      return MakeError("bad_calibration",
                       "'" + key + "' has a bad number: " + token);
    }
  }
  if (values.size() != count) {
    return MakeError("bad_calibration",
                     "'" + key + "' has " + std::to_string(values.size()) +
                         " numbers, not " + std::to_string(count));
  }
  return values;
}

std::string Scalar(const std::string& text, const std::string& key) {
  const size_t at = FindKey(text, key);
  if (at == std::string::npos) return "";
  const size_t end = text.find('\n', at);
  std::string value = text.substr(at, end - at);
  const size_t a = value.find_first_not_of(" \t\"'");
  const size_t b = value.find_last_not_of(" \t\"'\r");
  return a == std::string::npos ? "" : value.substr(a, b - a + 1);
}

}  // namespace

Result<CameraSensor> ReadEurocCamera(std::istream& yaml) {
  const std::string text = StripComments(yaml);
  const std::string model = Scalar(text, "camera_model");
  if (model != "pinhole") {
    return MakeError("bad_calibration",
                     "camera_model '" + model + "' is not supported (pinhole)");
  }
  const std::string distortion = Scalar(text, "distortion_model");
  if (distortion != "radial-tangential" && distortion != "radtan") {
    return MakeError("bad_calibration",
                     "distortion_model '" + distortion +
                         "' is not supported (radial-tangential)");
  }
  const size_t t_bs = FindKey(text, "T_BS");
  if (t_bs == std::string::npos) {
    return MakeError("bad_calibration", "'T_BS' is missing");
  }
  auto matrix = NumberList(text, "data", 16, t_bs);
  auto resolution = NumberList(text, "resolution", 2);
  auto intrinsics = NumberList(text, "intrinsics", 4);
  auto coefficients = NumberList(text, "distortion_coefficients", 4);
  for (auto* r : {&matrix, &resolution, &intrinsics, &coefficients}) {
    if (!*r) return MakeError(r->error().code, r->error().message);
  }
  CameraSensor sensor;
  Eigen::Matrix4d t;
  for (int i = 0; i < 16; ++i) t(i / 4, i % 4) = (*matrix)[i];
  const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-3 ||
      r.determinant() < 0) {
    return MakeError("bad_calibration", "T_BS's rotation is not a rotation");
  }
  // Re-orthonormalise the printed digits.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  sensor.body_T_camera.linear() = svd.matrixU() * svd.matrixV().transpose();
  sensor.body_T_camera.translation() = t.topRightCorner<3, 1>();
  PinholeCamera& c = sensor.camera;
  c.width_px = static_cast<int>((*resolution)[0]);
  c.height_px = static_cast<int>((*resolution)[1]);
  c.fx = (*intrinsics)[0];
  c.fy = (*intrinsics)[1];
  c.cx = (*intrinsics)[2];
  c.cy = (*intrinsics)[3];
  c.k1 = (*coefficients)[0];
  c.k2 = (*coefficients)[1];
  c.p1 = (*coefficients)[2];
  c.p2 = (*coefficients)[3];
  if (c.width_px <= 0 || c.height_px <= 0 || !(c.fx > 0) || !(c.fy > 0)) {
    return MakeError("bad_calibration",
                     "resolution and focal lengths must be positive");
  }
  return sensor;
}

Result<StereoRig> ReadEurocStereoRig(std::istream& left_yaml,
                                     std::istream& right_yaml) {
  auto left = ReadEurocCamera(left_yaml);
  if (!left) {
    return MakeError(left.error().code, "left: " + left.error().message);
  }
  auto right = ReadEurocCamera(right_yaml);
  if (!right) {
    return MakeError(right.error().code, "right: " + right.error().message);
  }
  StereoRig rig;
  rig.left = left->camera;
  rig.right = right->camera;
  rig.body_T_left = left->body_T_camera;
  rig.body_T_right = right->body_T_camera;
  return rig;
}

Result<std::vector<Eigen::Isometry3d>> ReadPoseCsv(std::istream& csv) {
  std::vector<Eigen::Isometry3d> poses;
  std::string line;
  int number = 0;
  bool header_seen = false;
  while (std::getline(csv, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      header_seen = true;
      continue;
    }
    for (char& c : line) {
      if (c == ',') c = ' ';
    }
    std::istringstream fields(line);
    std::string index, role, stamp;
    double qw, qx, qy, qz, px, py, pz;
    if (!(fields >> index >> role >> stamp >> qw >> qx >> qy >> qz >> px >>
          py >> pz)) {
      return MakeError("bad_poses",
                       "line " + std::to_string(number) + " is not a pose");
    }
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!(std::abs(q.norm() - 1) < 1e-3) ||
        !Eigen::Vector3d(px, py, pz).allFinite()) {
      return MakeError("bad_poses", "line " + std::to_string(number) +
                                        ": not a unit quaternion or not "
                                        "finite");
    }
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = q.normalized().toRotationMatrix();
    t.translation() = Eigen::Vector3d(px, py, pz);
    poses.push_back(t);
  }
  return poses;
}

}  // namespace canary::mapping
