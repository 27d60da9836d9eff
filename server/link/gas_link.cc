#include "server/link/gas_link.h"

namespace canary::server {

namespace {

RobotMessageOrigin OriginOf(const RobotState& robot,
                            const robot_link::Envelope& env, Time received) {
  return {robot.view.id,
          robot.boot_id,
          env.seq,
          env.stamp,
          robot.clock.ToStation(env.stamp),
          received};
}

}  // namespace

void GasLink::AddReading(RobotState& robot, const robot_link::Envelope& env,
                         const robot_link::GasReading& sent, Time received) {
  GasReadingIn in;
  in.from = OriginOf(robot, env, received);
  in.reading = sent;
  in.placed = deps_.motion->Place(robot, env.stamp, sent.odometry_pose);
  const GasOutcome outcome =
      deps_.pipeline->Accept(in, robot.gas, deps_.site_frame->frame());
  if (outcome.shown) {
    robot.view.gas[sent.gas] =
        GasLatest{outcome.shown->value, outcome.shown->unit, env.stamp,
                  outcome.shown->flags};
    robot.dirty = true;
  }
  if (outcome.refused && deps_.refuse) {
    deps_.refuse(robot, *outcome.refused, env.seq);
  }
}

void GasLink::AddWarning(RobotState& robot, const robot_link::Envelope& env,
                         const robot_link::Warning& w, Time received) {
  WarningIn in;
  in.from = OriginOf(robot, env, received);
  in.warning = w;
  if (w.odometry_pose &&
      robot.track.CorrectionKnown(ToUnixSeconds(env.stamp))) {
    in.corrected_pose = robot.track.CorrectReportedPose(
        ToUnixSeconds(env.stamp), *w.odometry_pose);
  }
  if (deps_.pipeline->AcceptWarning(in, deps_.site_frame->frame())) {
    robot.view.warnings++;
  }
}

}  // namespace canary::server
