#include "server/core/core_services.h"

namespace canary::server {

CoreServices::CoreServices(CoreOptions options, storage::StationStore store_in,
                           const geo::LocalFrame& configured_frame,
                           const Clock* clock, Hooks hooks_in)
    : hooks(std::move(hooks_in)),
      store(std::move(store_in)),
      health(options.db_path, clock),
      gas_maps(options.gas_maps),
      gas_sensors(options.gas_sensors),
      alarms(AlarmBookOptions{}, &store, &health,
             AlarmBook::Hooks{hooks.alarm_shown,
                              // Its lifecycle goes on from here (still open:
                              // the row says active).
                              [this](const storage::AlarmRecord& a) {
                                gas_alarms.StoredLate(a);
                              }}),
      gas_alarms(options.thresholds, &alarms, &store, &health),
      readings(ReadingsRecorderOptions{}, &store, &health),
      gas(GasPipelineOptions{}, &gas_sensors, &gas_maps, &gas_alarms, &alarms,
          &readings, hooks.gas),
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
              hooks.regeoreferenced,
              [this](const std::string& message) { health.Failed(message); }}),
      commands(CommandTrackerOptions{}, &store, clock,
               CommandTracker::Hooks{hooks.send_command, hooks.command_changed,
                                     [this](const std::string& message) {
                                       health.Failed(message);
                                     }}) {}

}  // namespace canary::server
