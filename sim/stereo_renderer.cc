#include "sim/stereo_renderer.h"

#include <algorithm>
#include <cmath>

namespace canary::sim {
namespace {

uint32_t Hash(int32_t x, int32_t y, uint32_t salt) {
  uint32_t h = static_cast<uint32_t>(x) * 0x8da6b343u ^
               static_cast<uint32_t>(y) * 0xd8163841u ^ salt * 0xcb1ab31fu;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return h;
}

double Lattice(int32_t x, int32_t y, uint32_t salt) {
  return (Hash(x, y, salt) & 0xffffff) / static_cast<double>(0xffffff);
}

double ValueNoise(double u, double v, uint32_t salt) {
  const double fu = std::floor(u), fv = std::floor(v);
  const auto iu = static_cast<int32_t>(fu), iv = static_cast<int32_t>(fv);
  double tu = u - fu, tv = v - fv;
  tu = tu * tu * (3 - 2 * tu);  // Smoothstep: no creases at the lattice.
  tv = tv * tv * (3 - 2 * tv);
  const double a = Lattice(iu, iv, salt), b = Lattice(iu + 1, iv, salt),
               c = Lattice(iu, iv + 1, salt), d = Lattice(iu + 1, iv + 1, salt);
  return (a + (b - a) * tu) + ((c + (d - c) * tu) - (a + (b - a) * tu)) * tv;
}

}  // namespace

double SurfaceTexture(double u, double v, uint32_t salt,
                      double base_frequency_per_m) {
  double sum = 0, weight = 0, amplitude = 1, f = base_frequency_per_m;
  for (int octave = 0; octave < 4; ++octave) {
    sum += amplitude * ValueNoise(u * f, v * f, salt + 7919u * octave);
    weight += amplitude;
    amplitude *= 0.55;
    f *= 2.1;
  }
  return sum / weight;
}

StereoRenderer::StereoRenderer(const Scenario& scenario, mapping::StereoRig rig,
                               StereoRenderOptions options)
    : scenario_(scenario),
      walls_(WallSegments(scenario)),
      rig_(std::move(rig)),
      options_(options),
      noise_(options.seed * 977 + 5) {}

std::pair<mapping::GrayImage, mapping::GrayImage> StereoRenderer::Render(
    double x_m, double y_m, double z_m, double yaw_rad) {
  Eigen::Isometry3d site_T_base = Eigen::Isometry3d::Identity();
  site_T_base.linear() =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  site_T_base.translation() = Eigen::Vector3d(x_m, y_m, z_m);
  return {RenderCamera(rig_.left, site_T_base * rig_.body_T_left),
          RenderCamera(rig_.right, site_T_base * rig_.body_T_right)};
}

mapping::GrayImage StereoRenderer::RenderCamera(
    const mapping::PinholeCamera& camera,
    const Eigen::Isometry3d& site_T_camera) {
  mapping::GrayImage image(camera.width_px, camera.height_px);
  const Eigen::Matrix3d r = site_T_camera.linear();
  const Eigen::Vector3d origin = site_T_camera.translation();
  const Point2 origin2{origin.x(), origin.y()};
  const double z0 = origin.z();
  const double roof = scenario_.roof_height_m;
  const double f = options_.texture_frequency_per_m;
  for (int u = 0; u < camera.width_px; ++u) {
    // The column's horizontal direction (the camera is level).
    const Eigen::Vector3d h =
        r * Eigen::Vector3d((u - camera.cx) / camera.fx, 0, 1);
    const double h_norm = std::hypot(h.x(), h.y());
    const RayHit hit =
        CastRay(walls_, origin2, std::atan2(h.y(), h.x()), 200.0);
    const double t_wall = hit.hit() ? hit.range_m / h_norm : kNoHit;
    // Where along the wall segment, for its texture.
    double wall_s = 0;
    if (hit.hit()) {
      const Segment& seg = walls_[hit.segment];
      const double hx = origin.x() + h.x() * t_wall,
                   hy = origin.y() + h.y() * t_wall;
      wall_s = std::hypot(hx - seg.a.x_m, hy - seg.a.y_m);
    }
    for (int v = 0; v < camera.height_px; ++v) {
      const double b = (v - camera.cy) / camera.fy;  // Down is +b.
      double t = kNoHit, texture = 0.5;
      enum { kNone, kWall, kFloor, kRoof } surface = kNone;
      if (hit.hit()) {
        const double z = z0 - b * t_wall;
        if (z >= 0 && z <= scenario_.wall_height_m) {
          t = t_wall;
          surface = kWall;
        }
      }
      if (b > 1e-9 && z0 / b < t) {
        t = z0 / b;
        surface = kFloor;
      } else if (b < -1e-9 && roof > z0 && (roof - z0) / -b < t) {
        const double tr = (roof - z0) / -b;
        if (!UnderSky(scenario_,
                      {origin.x() + h.x() * tr, origin.y() + h.y() * tr})) {
          t = tr;
          surface = kRoof;
        }
      }
      double value = 12;  // Open sky or nothing hit: dark.
      if (surface != kNone) {
        const double px = origin.x() + h.x() * t, py = origin.y() + h.y() * t;
        switch (surface) {
          case kWall:
            texture =
                SurfaceTexture(wall_s, z0 - b * t,
                               101 + static_cast<uint32_t>(hit.segment), f);
            break;
          case kFloor:
            texture = SurfaceTexture(px, py, 7, f * 1.3);
            break;
          default:
            texture = SurfaceTexture(px, py, 13, f);
            break;
        }
        const double distance = t * std::sqrt(h_norm * h_norm + b * b);
        // Contrast stretched: value noise bunches near its mean.
        const double shade = std::clamp(0.5 + 1.8 * (texture - 0.5), 0.0, 1.0);
        value =
            (25 + 215 * shade) / (1 + options_.lamp_falloff_per_m * distance);
      }
      value += noise_.Gaussian(options_.pixel_noise_sigma);
      image.at(u, v) =
          static_cast<uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  return image;
}

}  // namespace canary::sim
