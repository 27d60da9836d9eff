#include "server/link/link_service.h"

namespace canary::server {

namespace {

RobotLinkHandler::Handlers HandlersOf(LinkService& s) {
  RobotLinkHandler::Handlers h;
  h.odometry = [&s](RobotState& r, const robot_link::Envelope& env,
                    const robot_link::Odometry& o,
                    Time) { s.motion.AddOdometry(r, env, o); };
  h.gps = [&s](RobotState& r, const robot_link::Envelope& env,
               const robot_link::GpsFix& fix,
               Time) { s.motion.AddFix(r, env, fix); };
  h.scan = [&s](RobotState& r, const robot_link::Envelope&,
                const robot_link::LaserScanMessage& scan, Time) {
    s.mapping.AddScan(r, scan, s.deps.shed_scan && s.deps.shed_scan());
  };
  h.stereo = [&s](RobotState& r, const robot_link::Envelope& env,
                  const robot_link::StereoFrame& f,
                  Time) { s.mapping.AddStereoFrame(r, env, f); };
  h.cloud = [&s](RobotState& r, const robot_link::Envelope& env,
                 const robot_link::PointCloud& c,
                 Time) { s.mapping.AddCloud(r, env, c); };
  h.gas = [&s](RobotState& r, const robot_link::Envelope& env,
               const robot_link::GasReading& g,
               Time received) { s.gas.AddReading(r, env, g, received); };
  h.warning = [&s](RobotState& r, const robot_link::Envelope& env,
                   const robot_link::Warning& w,
                   Time received) { s.gas.AddWarning(r, env, w, received); };
  return h;
}

}  // namespace

LinkService::LinkService(LinkServiceOptions options, Deps deps_in)
    : deps(std::move(deps_in)),
      motion(
          options.motion,
          RobotMotion::Deps{
              &deps.core->readings, &deps.core->site_frame,
              [this](const RobotState& robot, const Pose3& pose, Time stamp) {
                deps.site3d->AddPose(
                    robot.view.id, robot_link::RobotKindName(robot.view.kind),
                    pose.x_m, pose.y_m, pose.z_m, ToUnixSeconds(stamp));
              }}),
      gas(GasLink::Deps{
          &deps.core->gas, &motion, &deps.core->site_frame,
          [this](const RobotState& robot, const Error& error, uint64_t seq) {
            if (auto s = robot.session.lock()) {
              handler.Reject(s, error, seq);
            }
          }}),
      mapping(options.mapping,
              SiteMapping::Deps{&robots, &motion, deps.site3d, deps.vision,
                                &deps.core->gas, &deps.core->alarms,
                                &deps.core->store, &deps.core->health,
                                &deps.core->site_frame,
                                [this](const storage::AlarmRecord& a) {
                                  if (deps.display)
                                    deps.display->ShowAlarmMoved(a);
                                }}),
      handler(
          options.link,
          RobotLinkHandler::Deps{
              &robots, deps.links, &deps.core->store, &deps.core->health,
              &deps.core->alarms, &deps.core->gas_sensors,
              &deps.core->site_frame, &deps.core->commands,
              &deps.core->gas_alarms, deps.clock, options.version, deps.sending,
              [this](const std::string& robot) {
                if (slam) slam->Reset(robot);  // A boot not seen this run.
              },
              HandlersOf(*this)}) {}

void LinkService::StartSlam(const SlamWorkerOptions& options,
                            std::function<void(std::function<void()>)> later) {
  slam = std::make_unique<SlamWorker>(
      options, [this, later = std::move(later)](SlamUpdate update) {
        later([this, u = std::make_shared<SlamUpdate>(std::move(update))] {
          mapping.ApplySlamUpdate(std::move(*u));
        });
      });
  mapping.set_slam(slam.get());
}

}  // namespace canary::server
