// A robot's gas messages from its link to the gas pipeline
// (server/core/gas_pipeline.h): whose and when (also on the station's
// clock), where it was taken (server/link/robot_motion.h), and what the
// robot's picture shows of it. Pipeline thread; not thread-safe.
#ifndef CANARY_SERVER_LINK_GAS_LINK_H_
#define CANARY_SERVER_LINK_GAS_LINK_H_

#include <functional>
#include <memory>
#include <optional>

#include "common/result.h"
#include "robot-link/protocol/messages.h"
#include "server/core/gas_pipeline.h"
#include "server/core/site_frame_service.h"
#include "server/link/robot_motion.h"
#include "server/link/robot_registry.h"

namespace canary::server {

class GasLink {
 public:
  struct Deps {
    GasPipeline* pipeline = nullptr;
    const RobotMotion* motion = nullptr;
    const SiteFrameService* site_frame = nullptr;
    // A reading the pipeline refused: an error frame to the robot.
    std::function<void(const RobotState& robot, const Error& error,
                       uint64_t seq)>
        refuse;
  };

  // Everything in 'deps' outlives this.
  explicit GasLink(Deps deps) : deps_(std::move(deps)) {}

  // Where a reading was taken (§ 3.10): by the robot's own odometry pose,
  // else the station's odometry history where that is honest, else a GPS
  // fix of the moment, else nowhere. An unplaced reading keeps its value
  // (it alarms), never a made-up position. Cost: GasPipeline::Accept.
  void AddReading(RobotState& robot, const robot_link::Envelope& env,
                  const robot_link::GasReading& reading, Time received);
  // A robot's own warning, at its odometry_pose through the station's
  // correction of that moment when known.
  void AddWarning(RobotState& robot, const robot_link::Envelope& env,
                  const robot_link::Warning& warning, Time received);

 private:
  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_GAS_LINK_H_
