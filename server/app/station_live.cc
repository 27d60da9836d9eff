// Station, the live feed (/live) and /api/health: broadcasts, the snapshot,
// robots and tiles at their rates, lagging dashboards. Becoming server/live
// (issue 25).
#include <unistd.h>

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/geo/mgrs.h"
#include "common/logging.h"
#include "common/security/token.h"
#include "mapping/features/known_rigs.h"
#include "mapping/grid/map_export.h"
#include "robot-link/protocol/codec.h"
#include "server/api/accounts_api.h"
#include "server/api/alarm_export.h"
#include "server/api/alarm_query.h"
#include "server/api/answer.h"
#include "server/api/export_job.h"
#include "server/api/query_params.h"
#include "server/api/spool_file.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/app/traffic_capture.h"
#include "server/app/views_3d.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::Decimate;
using station_internal::kMinAckInterval;
using station_internal::kSnapshotCommands;
using station_internal::kSnapshotTrajectoryPoints;
using station_internal::kTilesPerFrame;

void Station::SendLiveSnapshot(
    const std::shared_ptr<WebSocketSession>& session) {
  auto send = [&](std::string frame) {
    session->Send(std::make_shared<const std::string>(std::move(frame)), true);
  };
  send(HelloFrame({CANARY_VERSION, config_.grid, site_frame_->view(),
                   config_.thresholds, Now()}));
  std::vector<SnapshotRobot> robots;
  for (const auto& [id, r] : robots_) {
    robots.push_back({&r.view, SensorsOf(r),
                      Decimate(r.trajectory, kSnapshotTrajectoryPoints)});
  }
  std::vector<storage::CommandRecord> commands;
  if (auto list = store_.ListCommands("", kSnapshotCommands)) {
    commands = std::move(*list);
  } else {
    storage_health_.Failed(list.error().message);
  }
  std::vector<const Mission*> missions;
  for (const auto& [id, m] : missions_->missions()) missions.push_back(&m);
  const auto& planning = missions_->planning_map();
  send(SnapshotFrame(
      robots, missions,
      planning ? std::optional<uint64_t>(planning->version) : std::nullopt,
      {alarms_->recent().begin(), alarms_->recent().end()}, commands));
  for (auto& f : TileFrames(grid_, grid_.AllTiles(), kTilesPerFrame))
    send(std::move(f));
}

void Station::FlushRobots() {
  alarms_->RetryUnstored();
  // One time for the tick: the database writes for one robot must not make
  // the next one's ack look early.
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, r] : robots_) {
    // Cumulative acknowledgement of everything processed (alarms committed).
    const auto ack =
        r.seq.AckDue(alarms_->AckLimit(r.view.id, r.boot_id, r.seq.decided()),
                     now, kMinAckInterval);
    if (r.session_id != 0 && ack) {
      if (auto s = r.session.lock()) {
        // Persisted first: what is acknowledged is never taken again after a
        // station restart. If that fails, no ack this time (retried).
        bool saved = r.seq.Persisted(*ack);
        if (!saved) {
          if (auto st = store_.SaveLastSeq(id, r.boot_id, *ack); !st) {
            // Every tick while the disk fails: logged once, when it starts.
            storage_health_.Failed("saving robot " + id +
                                   "'s sequence: " + st.error().message);
          } else {
            storage_health_.Worked();
            r.seq.Saved(*ack);
            saved = true;
          }
        }
        if (saved) {
          SendToRobot(s, robot_link::EncodeAck(*ack));
          r.seq.Acked(*ack, now);
        }
      }
    }
    if (!r.dirty) continue;
    r.dirty = false;
    live_.Broadcast(
        RobotFrame(r.view, SensorsOf(r), r.trail_pending, r.trail_reset),
        false);
    r.trail_pending.clear();
    r.trail_reset = false;
  }
}

void Station::FlushTiles() {
  const auto dirty = grid_.TakeDirtyTiles();
  if (!dirty.empty()) ++site_map_version_;
  for (auto& f : TileFrames(grid_, dirty, kTilesPerFrame))
    live_.Broadcast(std::move(f), false);
  SubmitPlanningMap();
}

void Station::ResyncLaggingDashboards() {
  // A dashboard that lost frames (slow link) has holes in its map and
  // trails; send it the whole state again, which it takes as a reset.
  for (const auto& s : live_.TakeLagging()) {
    CANARY_LOG(Info) << "dashboard " << s->remote()
                     << " fell behind: sending the full state again";
    SendLiveSnapshot(s);
  }
}

void Station::BroadcastStats() {
  counters_.live_frames_dropped = live_.dropped_frames();
  live_.Broadcast(StatsFrame(HealthJson(), Now()), false);
}

Json Station::HealthJson() const {
  const GasPipeline::Counters& gas = gas_pipeline_->counters();
  std::size_t connected = 0;
  Json connected_ids = Json::array();
  for (const auto& [id, r] : robots_) {
    if (r.view.connected) {
      connected++;
      connected_ids.push_back(id);
    }
  }
  Json rejected = Json::object();
  for (const auto& [code, n] : rejected_by_code_) rejected[code] = n;
  const double uptime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_)
          .count();
  // Degraded stays after a failure: the history may have a gap the crew
  // must know about, even when writes work again.
  Json storage = {
      {"failing", storage_health_.view().failing},
      {"alarms_unstored", alarms_->unstored()},
      {"last_error", storage_health_.view().last_error.empty()
                         ? Json(nullptr)
                         : Json(storage_health_.view().last_error)},
      {"last_error_at",
       storage_health_.view().last_error.empty()
           ? Json(nullptr)
           : Json(FormatIso8601(storage_health_.view().last_error_at))}};
  return {
      {"status", storage_health_.view().errors > 0 ? "degraded" : "ok"},
      {"storage", std::move(storage)},
      {"version", CANARY_VERSION},
      {"uptime_s", std::round(uptime_s * 10) / 10},
      {"robots_connected", connected},
      {"connected_robots", std::move(connected_ids)},
      {"live_clients", live_.size()},
      {"messages_accepted", counters_.messages_accepted.load()},
      {"messages_rejected", counters_.messages_rejected.load()},
      {"rejected_by_code", std::move(rejected)},
      {"alarms_total", alarms_->counters().raised},
      {"alarms_cleared", gas_alarms_->counters().cleared},
      {"api_bad_parameters", api_counters_.bad_parameters.load()},
      {"alarm_exports", api_counters_.alarm_exports.load()},
      {"gas_map_readings", gas.map_readings.load()},
      {"gas_map_rejected", gas.map_rejected.load()},
      {"alarm_exports_failed", api_counters_.alarm_exports_failed.load()},
      {"readings_exports", api_counters_.readings_exports.load()},
      {"readings_exports_failed", api_counters_.readings_exports_failed.load()},
      {"gps_fixes_paired", site_frame_->counters().fixes_paired},
      {"site_frame_changes", site_frame_->counters().changes},
      {"alarms_regeoreferenced",
       site_frame_->counters().alarms_regeoreferenced},
      {"gas_readings_moved", gas.readings_moved.load()},
      {"alarms_moved", counters_.alarms_moved.load()},
      {"site3d", Site3dHealthJson(site3d_->Health())},
      {"vision", VisionHealthJson(vision_->Health())},
      {"stereo_frames_without_pose",
       counters_.stereo_frames_without_pose.load()},
      {"stereo_unknown_calibration",
       counters_.stereo_unknown_calibration.load()},
      {"clouds_without_pose", counters_.clouds_without_pose.load()},
      {"stamps_before_history", counters_.stamps_before_history.load()},
      {"gas_readings_at_height", gas.at_height.load()},
      {"gas_readings_stored", readings_->counters().readings_stored},
      {"gas_reading_batches_failed",
       readings_->counters().reading_batches_failed},
      {"gas_readings_flagged", gas.flagged_readings.load()},
      {"gas_readings_unplaced", gas.unplaced.load()},
      {"gas_readings_placed",
       {{"robot_pose", gas.placed_by_robot_pose.load()},
        {"odometry", gas.placed_by_odometry.load()},
        {"gps", gas.placed_by_gps.load()},
        {"unknown", gas.unplaced.load()}}},
      {"warnings_placed_by_robot_pose",
       gas.warnings_placed_by_robot_pose.load()},
      {"odometry_corrections_stored", readings_->counters().corrections_stored},
      {"odometry_corrections_dropped",
       readings_->counters().corrections_dropped},
      {"odometry_correction_batches_failed",
       readings_->counters().correction_batches_failed},
      {"sensor_record_reloads", counters_.sensor_record_reloads.load()},
      {"gas_readings_dropped", readings_->counters().readings_dropped},
      {"cross_sensitivity_failures", gas_sensors_.cross_failures()},
      {"missions",
       {{"plans_made", missions_->counters().plans_made.load()},
        {"plans_failed", missions_->counters().plans_failed.load()},
        {"paths_sent", missions_->counters().paths_sent.load()},
        {"replans", missions_->counters().replans.load()},
        {"done", missions_->counters().done.load()},
        {"failed", missions_->counters().failed.load()},
        {"planner", config_.missions.planner},
        {"maps_built", planning_->counters().maps_built.load()},
        {"maps_cancelled", planning_->counters().maps_cancelled.load()},
        {"map_build_failures", planning_->counters().map_build_failures.load()},
        {"last_build_s", planning_->counters().last_build_s.load()},
        {"jobs_refused", planning_->counters().jobs_refused.load()}}},
      {"site_frame",
       [&] {
         const auto view = site_frame_->view();
         Json j = SiteFrameJson(site_frame_->view());
         j["pending"] = view.last_refusal.empty() ? Json(nullptr)
                                                  : Json(view.last_refusal);
         j["regeoreferencing"] = view.regeoreferencing;
         return j;
       }()},
      {"duplicates_dropped",
       counters_.duplicates_dropped.load() + alarms_->counters().duplicates},
      {"storage_errors", storage_health_.view().errors},
      {"scans_inserted", counters_.scans_inserted.load()},
      {"scans_without_pose", counters_.scans_without_pose.load()},
      {"scans_shed", counters_.scans_shed.load()},
      {"grid_tiles", grid_.tile_count()},
      {"slam",
       slam_
           ? Json{{"scans_submitted", slam_->counters().scans_submitted.load()},
                  {"scans_skipped", slam_->counters().scans_skipped.load()},
                  {"scans_dropped", slam_->counters().scans_dropped.load()},
                  {"scans_rejected", slam_->counters().scans_rejected.load()},
                  {"updates", slam_->counters().updates.load()},
                  {"relocalized", slam_->counters().relocalized.load()},
                  {"relocalization_failed",
                   slam_->counters().relocalization_failed.load()},
                  {"queued", slam_->queued()}}
           : Json(nullptr)},
      {"grid_cells_dropped", counters_.grid_cells_dropped.load()},
      {"dropped_frames", counters_.live_frames_dropped.load()},
      {"auth_failures", counters_.auth_failures.load()},
      {"login_failures", auth_->login_failures()},
      {"logins_refused", auth_->logins_refused()},
      {"commands_sent", counters_.commands_sent.load()},
      {"warnings_stored", alarms_->counters().warnings_stored},
      {"http_connections", connection_limit_ ? connection_limit_->open() : 0},
      {"http_connections_refused",
       connection_limit_ ? connection_limit_->refused() : 0},
      {"http_requests_refused",
       http_counters_ ? http_counters_->requests_refused.load() : 0},
      {"http_read_timeouts",
       http_counters_ ? http_counters_->read_timeouts.load() : 0},
      {"tls_handshakes_failed",
       http_counters_ ? http_counters_->tls_handshakes_failed.load() : 0}};
}

}  // namespace canary::server
