// Stereo images for the simulated ground robot, so the visual chain (SURF,
// stereo matching, the feature map, localisation) runs end to end with a
// known truth. A ray caster: every pixel of a pinhole camera is traced to
// the first wall (the scenario's walls and obstacles extruded to
// wall_height_m), the floor or the roof, and shaded with a texture fixed to
// that surface (fractal value noise: rock on walls and roof, dust on the
// floor), dimmed with distance like a robot's lamps, plus Gaussian sensor
// noise. Texture is anchored to the world, so the same spot looks the same
// from both cameras and from later poses.
//
// Cameras must be level (no roll or pitch; the rig of known_rigs.h is): a
// column of pixels then shares one horizontal ray, cast once. Cost per image
// O(columns x segments + pixels). Deterministic: noise from a seeded stream.
#ifndef CANARY_SIM_STEREO_RENDERER_H_
#define CANARY_SIM_STEREO_RENDERER_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "mapping/features/gray_image.h"
#include "mapping/features/stereo.h"
#include "sim/geometry.h"
#include "sim/robot_model.h"
#include "sim/scenario.h"

namespace canary::sim {

struct StereoRenderOptions {
  double pixel_noise_sigma = 2.0;        // Grey levels.
  double texture_frequency_per_m = 3.0;  // Coarsest octave.
  double lamp_falloff_per_m = 0.04;      // Brightness 1 / (1 + k d).
  uint64_t seed = 1;
};

class StereoRenderer {
 public:
  StereoRenderer(const Scenario& scenario, mapping::StereoRig rig,
                 StereoRenderOptions options = {});

  // Both images of the rig on a base at site (x, y, z) facing yaw.
  std::pair<mapping::GrayImage, mapping::GrayImage> Render(double x_m,
                                                           double y_m,
                                                           double z_m,
                                                           double yaw_rad);
  const mapping::StereoRig& rig() const { return rig_; }

 private:
  mapping::GrayImage RenderCamera(const mapping::PinholeCamera& camera,
                                  const Eigen::Isometry3d& site_T_camera);

  const Scenario& scenario_;
  std::vector<Segment> walls_;
  mapping::StereoRig rig_;
  StereoRenderOptions options_;
  NoiseSource noise_;
};

// Fractal value noise in [0, 1] at (u, v) metres on surface `salt`.
double SurfaceTexture(double u, double v, uint32_t salt,
                      double base_frequency_per_m);

}  // namespace canary::sim

#endif  // CANARY_SIM_STEREO_RENDERER_H_
