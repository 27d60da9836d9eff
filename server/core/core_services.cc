#include "server/core/core_services.h"

#include "common/logging.h"

namespace canary::server {

CoreServices::CoreServices(CoreOptions options, storage::StationStore store_in,
                           const geo::LocalFrame& configured_frame,
                           const Clock* clock, Display* display_in,
                           Site3d* site3d, Hooks hooks_in)
    : hooks(std::move(hooks_in)),
      display(display_in),
      store(std::move(store_in)),
      health(options.db_path, clock),
      gas_maps(options.gas_maps),
      gas_sensors(options.gas_sensors),
      alarms(AlarmBookOptions{}, &store, &health,
             AlarmBook::Hooks{
                 [this](const storage::AlarmRecord& a, AlarmBook::Shown how,
                        bool stored, bool must_deliver) {
                   display->ShowAlarm(a, how, stored, must_deliver);
                 },
                 // Its lifecycle goes on from here (still open:
                 // the row says active).
                 [this](const storage::AlarmRecord& a) {
                   gas_alarms.StoredLate(a);
                 }}),
      gas_alarms(options.thresholds, &alarms, &store, &health),
      readings(ReadingsRecorderOptions{}, &store, &health),
      gas(GasPipelineOptions{}, &gas_sensors, &gas_maps, &gas_alarms, &alarms,
          &readings,
          GasPipeline::Hooks{
              [this](const GasShown& g) { display->ShowGas(g); },
              [site3d](const std::string& robot, const std::string& gas,
                       const std::string& unit, const Pose3& where,
                       double value, double t_s) {
                if (site3d == nullptr) return;
                if (auto st = site3d->AddGas(robot, gas, unit, where.x_m,
                                             where.y_m, where.z_m, value, t_s);
                    !st) {
                  CANARY_LOG(Debug) << "3D gas map refused a reading of "
                                    << robot << ": " << st.error().message;
                }
              }}),
      site_frame(
          options.site_fit, configured_frame, &store, clock,
          SiteFrameService::Hooks{
              hooks.slam_pose_at,
              [this](const geo::LocalFrame& tie) {
                alarms.ForEachInMemory([&](storage::AlarmRecord& a) {
                  if (a.georef == "site_frame") PlaceInWgs84(tie, a);
                });
              },
              [this] {
                hooks.later([this] { site_frame.ContinueRegeoreference(); });
              },
              [this] { display->ShowAllAgain(); },
              [this](const std::string& message) { health.Failed(message); }}),
      commands(CommandTrackerOptions{}, &store, clock,
               CommandTracker::Hooks{hooks.send_command,
                                     [this](const storage::CommandRecord& c) {
                                       display->ShowCommand(c);
                                       if (hooks.command_changed)
                                         hooks.command_changed(c);
                                     },
                                     [this](const std::string& message) {
                                       health.Failed(message);
                                     }}) {}

}  // namespace canary::server
