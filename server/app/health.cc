#include "server/app/health.h"

#include <cmath>

#include "common/time.h"
#include "server/views/json_views.h"
#include "server/views/views_3d.h"

namespace canary::server {

using Json = nlohmann::json;

Json HealthJson(const HealthSources& s) {
  const CoreServices& core = *s.core;
  const LinkService& link = *s.link;
  std::vector<std::string> connected_robots;
  for (const auto& [id, r] : link.robots) {
    if (r.view.connected) connected_robots.push_back(id);
  }
  const GasPipeline::Counters& gas = core.gas.counters();
  const std::size_t connected = connected_robots.size();
  Json connected_ids = connected_robots;
  Json rejected = Json::object();
  for (const auto& [code, n] : link.handler.rejected_by_code())
    rejected[code] = n;
  const double uptime_s = s.uptime_s;
  // Degraded stays after a failure: the history may have a gap the crew
  // must know about, even when writes work again.
  Json storage = {
      {"failing", core.health.view().failing},
      {"alarms_unstored", core.alarms.unstored()},
      {"last_error", core.health.view().last_error.empty()
                         ? Json(nullptr)
                         : Json(core.health.view().last_error)},
      {"last_error_at",
       core.health.view().last_error.empty()
           ? Json(nullptr)
           : Json(FormatIso8601(core.health.view().last_error_at))}};
  return {
      {"status", core.health.view().errors > 0 ? "degraded" : "ok"},
      {"storage", std::move(storage)},
      {"version", CANARY_VERSION},
      {"uptime_s", std::round(uptime_s * 10) / 10},
      {"robots_connected", connected},
      {"connected_robots", std::move(connected_ids)},
      {"live_clients", s.live_clients},
      {"messages_accepted", link.handler.counters().messages_accepted.load()},
      {"messages_rejected", link.handler.counters().messages_rejected.load()},
      {"rejected_by_code", std::move(rejected)},
      {"alarms_total", core.alarms.counters().raised},
      {"alarms_cleared", core.gas_alarms.counters().cleared},
      {"api_bad_parameters", s.api->bad_parameters.load()},
      {"alarm_exports", s.api->alarm_exports.load()},
      {"gas_map_readings", gas.map_readings.load()},
      {"gas_map_rejected", gas.map_rejected.load()},
      {"alarm_exports_failed", s.api->alarm_exports_failed.load()},
      {"readings_exports", s.api->readings_exports.load()},
      {"readings_exports_failed", s.api->readings_exports_failed.load()},
      {"gps_fixes_paired", core.site_frame.counters().fixes_paired},
      {"site_frame_changes", core.site_frame.counters().changes},
      {"alarms_regeoreferenced",
       core.site_frame.counters().alarms_regeoreferenced},
      {"gas_readings_moved", gas.readings_moved.load()},
      {"alarms_moved", link.mapping.counters().alarms_moved.load()},
      {"site3d", Site3dHealthJson(s.site3d)},
      {"vision", VisionHealthJson(s.vision)},
      {"stereo_frames_without_pose",
       link.mapping.counters().stereo_frames_without_pose.load()},
      {"stereo_unknown_calibration",
       link.mapping.counters().stereo_unknown_calibration.load()},
      {"clouds_without_pose",
       link.mapping.counters().clouds_without_pose.load()},
      {"stamps_before_history",
       link.motion.counters().stamps_before_history.load()},
      {"gas_readings_at_height", gas.at_height.load()},
      {"gas_readings_stored", core.readings.counters().readings_stored},
      {"gas_reading_batches_failed",
       core.readings.counters().reading_batches_failed},
      {"gas_readings_flagged", gas.flagged_readings.load()},
      {"gas_readings_unplaced", gas.unplaced.load()},
      {"gas_readings_placed",
       {{"robot_pose", gas.placed_by_robot_pose.load()},
        {"odometry", gas.placed_by_odometry.load()},
        {"gps", gas.placed_by_gps.load()},
        {"unknown", gas.unplaced.load()}}},
      {"warnings_placed_by_robot_pose",
       gas.warnings_placed_by_robot_pose.load()},
      {"odometry_corrections_stored",
       core.readings.counters().corrections_stored},
      {"odometry_corrections_dropped",
       core.readings.counters().corrections_dropped},
      {"odometry_correction_batches_failed",
       core.readings.counters().correction_batches_failed},
      {"sensor_record_reloads", core.sensor_record_reloads()},
      {"gas_readings_dropped", core.readings.counters().readings_dropped},
      {"cross_sensitivity_failures", core.gas_sensors.cross_failures()},
      {"missions",
       {{"plans_made", s.missions->counters().plans_made.load()},
        {"plans_failed", s.missions->counters().plans_failed.load()},
        {"paths_sent", s.missions->counters().paths_sent.load()},
        {"replans", s.missions->counters().replans.load()},
        {"done", s.missions->counters().done.load()},
        {"failed", s.missions->counters().failed.load()},
        {"planner", s.planner},
        {"maps_built", s.planning->counters().maps_built.load()},
        {"maps_cancelled", s.planning->counters().maps_cancelled.load()},
        {"map_build_failures",
         s.planning->counters().map_build_failures.load()},
        {"last_build_s", s.planning->counters().last_build_s.load()},
        {"jobs_refused", s.planning->counters().jobs_refused.load()}}},
      {"site_frame",
       [&] {
         const auto view = core.site_frame.view();
         Json j = SiteFrameJson(core.site_frame.view());
         j["pending"] = view.last_refusal.empty() ? Json(nullptr)
                                                  : Json(view.last_refusal);
         j["regeoreferencing"] = view.regeoreferencing;
         return j;
       }()},
      {"duplicates_dropped", link.handler.counters().duplicates_dropped.load() +
                                 core.alarms.counters().duplicates},
      {"storage_errors", core.health.view().errors},
      {"scans_inserted", link.mapping.counters().scans_inserted.load()},
      {"scans_without_pose", link.mapping.counters().scans_without_pose.load()},
      {"scans_shed", link.mapping.counters().scans_shed.load()},
      {"grid_tiles", link.mapping.grid().tile_count()},
      {"slam",
       s.slam
           ? Json{{"scans_submitted",
                   s.slam->counters().scans_submitted.load()},
                  {"scans_skipped", s.slam->counters().scans_skipped.load()},
                  {"scans_dropped", s.slam->counters().scans_dropped.load()},
                  {"scans_rejected", s.slam->counters().scans_rejected.load()},
                  {"updates", s.slam->counters().updates.load()},
                  {"relocalized", s.slam->counters().relocalized.load()},
                  {"relocalization_failed",
                   s.slam->counters().relocalization_failed.load()},
                  {"queued", s.slam->queued()}}
           : Json(nullptr)},
      {"grid_cells_dropped", link.mapping.counters().grid_cells_dropped.load()},
      {"dropped_frames", s.station->live_frames_dropped.load()},
      {"live_robot_hz", s.live_robot_hz},
      {"auth_failures", link.handler.counters().auth_failures.load()},
      {"login_failures", s.auth->login_failures()},
      {"logins_refused", s.auth->logins_refused()},
      {"commands_sent", link.handler.counters().commands_sent.load()},
      {"warnings_stored", core.alarms.counters().warnings_stored},
      {"http_connections", s.connection_limit ? s.connection_limit->open() : 0},
      {"http_connections_max",
       s.connection_limit ? s.connection_limit->max_total() : 0},
      {"http_connections_refused",
       s.connection_limit ? s.connection_limit->refused() : 0},
      {"http_requests_refused", s.http ? s.http->requests_refused.load() : 0},
      {"http_read_timeouts", s.http ? s.http->read_timeouts.load() : 0},
      {"tls_handshakes_failed",
       s.http ? s.http->tls_handshakes_failed.load() : 0},
      {"websocket_upgrades_refused",
       s.links ? s.links->counters().upgrades_refused : 0},
      {"robot_links_displaced",
       s.links ? s.links->counters().waiting_displaced : 0}};
}

}  // namespace canary::server
