// Stereo rigs the station knows by the name a stereo_frame carries
// (docs/robot-link.md 6.1): the simulator's, and EuRoC's VI-sensor (the
// numbers of ../shared/datasets/vision/euroc_v1_01, for canary-replay
// --stereo). The body frame of a rig is the robot's base frame: x forward,
// y left, z up (EuRoC's: its IMU frame).
#ifndef CANARY_MAPPING_FEATURES_KNOWN_RIGS_H_
#define CANARY_MAPPING_FEATURES_KNOWN_RIGS_H_

#include <optional>
#include <string_view>

#include "mapping/features/stereo.h"

namespace canary::mapping {

// "canary-sim-stereo-v1": two 640 x 480 pinhole cameras (focal 460 px, no
// distortion), 12 cm apart, 0.5 m above the floor and 0.2 m ahead of the
// base's centre, looking forward, level.
inline constexpr std::string_view kSimStereoRig = "canary-sim-stereo-v1";
StereoRig SimStereoRig();

std::optional<StereoRig> KnownStereoRig(std::string_view name);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_FEATURES_KNOWN_RIGS_H_
