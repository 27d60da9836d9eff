// The station's wiring: the services of core/, link/, live/ and api/ and
// the workers, made and joined through their hooks, started and stopped,
// and their timers. Network threads decode robot frames and hand them to
// one pipeline thread, which owns all mutable state (robots, the maps,
// alarms, the database connection) so none of it needs a lock; the
// dashboards get their frames through bounded session queues
// (docs/ARCHITECTURE.md: Threads).
#ifndef CANARY_SERVER_APP_STATION_H_
#define CANARY_SERVER_APP_STATION_H_

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "common/geo/local_frame.h"
#include "robot-link/protocol/codec.h"
#include "robot-link/protocol/messages.h"
#include "server/api/alarms_api.h"
#include "server/api/api_call.h"
#include "server/api/api_router.h"
#include "server/api/commands_api.h"
#include "server/api/gas_maps_api.h"
#include "server/api/missions_api.h"
#include "server/api/planning_map_cache.h"
#include "server/api/robots_api.h"
#include "server/api/routes.h"
#include "server/api/sensors_api.h"
#include "server/api/site_3d_api.h"
#include "server/app/config.h"
#include "server/app/health.h"
#include "server/app/websocket_endpoints.h"
#include "server/auth/auth_service.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/command_tracker.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_maps.h"
#include "server/core/gas_pipeline.h"
#include "server/core/gas_sensors.h"
#include "server/core/mission.h"
#include "server/core/mission_control.h"
#include "server/core/readings_recorder.h"
#include "server/core/sensor_records.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/link/gas_link.h"
#include "server/link/link_registry.h"
#include "server/link/robot_link_handler.h"
#include "server/link/robot_motion.h"
#include "server/link/robot_registry.h"
#include "server/link/site_mapping.h"
#include "server/live/live_feed.h"
#include "server/live/live_publisher.h"
#include "server/net/http_session.h"
#include "server/net/websocket_session.h"
#include "server/workers/planning_worker.h"
#include "server/workers/site_3d.h"
#include "server/workers/slam_worker.h"
#include "server/workers/vision_worker.h"
#include "storage/sensor_store.h"
#include "storage/station_store.h"

namespace canary::server {

class Station : public HttpApplication,
                public std::enable_shared_from_this<Station> {
 public:
  Station(StationConfig config, storage::StationStore store,
          geo::LocalFrame frame, std::shared_ptr<AuthService> auth);
  ~Station() override;

  // Its open and refused HTTP connections appear on /api/health. Call before
  // Start.
  void ShowConnectionLimit(std::shared_ptr<const ConnectionLimit> limit) {
    connection_limit_ = std::move(limit);
  }
  // The HTTP sessions' refusals (TLS handshakes, malformed requests, read
  // timeouts) appear on /api/health. Call before Start.
  void ShowHttpCounters(std::shared_ptr<const HttpCounters> counters) {
    http_counters_ = std::move(counters);
  }
  // Starts the pipeline thread and its timers.
  void Start();
  // Thread-safe. Closes every WebSocket with "going away" and stops timers.
  void BeginShutdown();
  // WebSockets still open (for the shutdown grace period).
  std::size_t open_websockets() const;
  // Joins the pipeline thread and checkpoints the database. Call after the
  // network threads have stopped.
  void Stop();

  // HttpApplication (network threads). Every /api/ request is matched
  // against ApiRoutes() and its access checked (session, role, CSRF token,
  // origin) here, before any handler runs.
  void HandleApi(const HttpRequest& request, const std::string& remote,
                 std::function<void(HttpResponse)> respond) override;
  std::optional<HttpResponse> CheckFileAccess(
      const HttpRequest& request) override;
  // To both WebSocket endpoints (server/app/websocket_endpoints.h).
  void HandleUpgrade(AnyStream&& stream, HttpRequest request) override;

 private:
  // Pipeline thread: the routes of the station's own state (health, the
  // robots, the map and trajectory downloads).
  HttpResponse StationRoutes(const HttpRequest& request, const ApiCall& call);
  // Closes dashboards whose login session ended (logout, expiry, account
  // disabled or changed).
  void CloseEndedDashboardSessions();
  void FlushRobots();
  void FlushTiles();
  void BroadcastStats();
  void ScheduleTimers();
  void RobotsTick();
  void TilesTick();
  void StatsTick();
  nlohmann::json HealthJson() const;
  // The feature map to the database when it changed (pipeline thread).
  void SaveFeatureMap(bool force);

  const StationConfig config_;
  const std::shared_ptr<AuthService> auth_;
  std::shared_ptr<const ConnectionLimit> connection_limit_;
  std::shared_ptr<const HttpCounters> http_counters_;
  const bool tls_ = !config_.tls_cert_path.empty();  // The port serves TLS.
  const SystemClock clock_;
  // Whether the database takes writes (every writer reports here).
  StorageHealth storage_health_{config_.db_path, &clock_};
  const std::chrono::steady_clock::time_point started_ =
      std::chrono::steady_clock::now();

  boost::asio::io_context pipeline_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type>
      pipeline_guard_;
  std::thread pipeline_thread_;
  // One worker for logins and account changes: Argon2id takes ~0.1 s and
  // 64 MiB, so they run one at a time, off the network and pipeline
  // threads, with a bounded queue.
  boost::asio::io_context auth_worker_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type>
      auth_worker_guard_;
  std::thread auth_thread_;
  boost::asio::steady_timer robots_timer_, tiles_timer_, stats_timer_;
  std::atomic<bool> shutting_down_{false};

  // Open WebSockets of both kinds, the limits before authentication, the
  // hello deadline (server/link; thread-safe).
  LinkRegistry links_;

  // Pipeline-thread state.
  storage::StationStore store_;
  // Null when config_.slam_enabled is false. Declared after the state its
  // updates touch, so it stops (in Stop) before that goes.
  std::unique_ptr<SlamWorker> slam_;
  // Per gas, all robots; pipeline thread.
  GasMaps gas_maps_;
  // A reading's way from the link to the maps, the records and the alarm
  // rules (server/core/gas_pipeline.h).
  std::optional<GasPipeline> gas_pipeline_;
  // The robots of this run and the links that carry them (server/link).
  RobotRegistry robots_;  // At most 64.
  LiveFeed live_;         // The dashboards (server/live).
  // What they are sent, and when (server/live/live_publisher.h).
  std::optional<LivePublisher> publisher_;
  // The alarms as stored, held and retried (server/core/alarm_book.h).
  std::optional<AlarmBook> alarms_;
  // Readings judged against the thresholds, the robots' own warnings
  // watched (server/core/gas_alarms.h).
  std::optional<GasAlarms> gas_alarms_;
  // The site frame's tie to WGS84: the configured origin and heading until
  // GPS fixes along the robots' tracks fit a better one.
  std::optional<SiteFrameService> site_frame_;
  // Gas readings and odometry corrections on their way to the database.
  std::optional<ReadingsRecorder> readings_;
  // Commands from issue to final state (server/core/command_tracker.h).
  std::optional<CommandTracker> commands_;
  // Where each robot is and was (server/link/robot_motion.h).
  std::optional<RobotMotion> motion_;
  // Its gas messages to the gas pipeline (server/link/gas_link.h).
  std::optional<GasLink> gas_link_;
  // The site's maps from the robots' scans, clouds and stereo frames, and
  // SLAM's updates (server/link/site_mapping.h). Made after the workers
  // it feeds.
  std::optional<SiteMapping> mapping_;
  // Every robot frame from its link to its handler, and the link's own
  // traffic (server/link/robot_link_handler.h).
  std::optional<RobotLinkHandler> link_;
  std::unique_ptr<class TrafficCapture> capture_;
  // /robot and /live on the network threads (made last in the
  // constructor: it reaches the link handler and the live publisher).
  std::optional<WebSocketEndpoints> endpoints_;
  // --- Mission control (station_missions.cc; pipeline thread) ---
  // Calibrations and sensor events from the database when they changed
  // (canary-calibrate writes beside the station); pipeline thread.
  void ReloadSensorRecords();
  // The robot's gas sensors' panel now.
  std::vector<SensorPanel> SensorsOf(const RobotState& robot) const;
  // Records, sends and shows a command ("storage_error" if it could not be
  // recorded: then nothing is sent).
  Result<storage::CommandRecord> IssueCommand(
      RobotState& robot, const robot_link::CommandArgs& args,
      const Actor& actor);
  // A new planning map: to the dashboards, then to mission control.
  void OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map);
  // What mission control sees of a robot (server/core/mission_control.h).
  std::optional<MissionRobot> MissionRobotOf(const std::string& robot_id) const;
  // The gas map to keep out of (core/gas_maps.h: GasMaps::Avoidance).
  Result<mapping::GasAvoidance> GasAvoidanceFor(
      const GasAvoidanceRequest& request) {
    return gas_maps_.Avoidance(
        request.gas, request.above,
        request.sigmas.value_or(config_.missions.gas_sigmas));
  }
  // Goals, exploration, plans and their watchdogs (pipeline thread; made in
  // the constructor, after the planning worker it posts to).
  std::optional<MissionControl> missions_;
  // The site map's version: rises when its tiles change.
  uint64_t site_map_version_ = 0;
  // Made on the planning worker, read by HTTP threads.
  PlanningMapCache planning_map_;
  StationCounters counters_;
  ApiCounters api_counters_;  // The handlers' (server/api).
  // /api/alarms (server/api/alarms_api.h; pipeline thread).
  std::optional<AlarmsApi> alarms_api_;
  // /api/gas_maps (server/api/gas_maps_api.h; pipeline thread).
  std::optional<GasMapsApi> gas_maps_api_;
  // /api/sensors, /api/readings/export (server/api/sensors_api.h; pipeline
  // thread).
  std::optional<SensorsApi> sensors_api_;
  // /api/commands, POST /api/robots/ID/commands, POST /api/robots
  // (server/api; pipeline thread).
  std::optional<CommandsApi> commands_api_;
  std::optional<RobotsApi> robots_api_;
  // Mission control's API (server/api/missions_api.h; pipeline thread).
  std::optional<MissionsApi> missions_api_;
  // The 3D routes and relocalisation (server/api/site_3d_api.h).
  std::optional<Site3dApi> site3d_api_;
  // Every /api/ request to its handler (server/api/api_router.h).
  std::optional<ApiRouter> router_;
  // Depth clouds, 3D tracks and gas: thread-safe, its own worker.
  std::unique_ptr<Site3d> site3d_;
  // Gas sensors: records on their own connection, state on the pipeline.
  std::optional<storage::SensorStore> sensor_store_;
  GasSensors gas_sensors_;
  std::optional<SensorRecords> sensor_records_;  // Made in Start.
  // SURF stereo and the visual feature map: its own worker.
  std::unique_ptr<VisionWorker> vision_;
  // Declared last: it stops first (in Stop), before the state its jobs'
  // answers touch.
  std::unique_ptr<PlanningWorker> planning_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_STATION_H_
