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
#include <chrono>
#include <memory>
#include <string>

#include "common/geo/local_frame.h"
#include "robot-link/protocol/messages.h"
#include "server/api/api_service.h"
#include "server/app/config.h"
#include "server/app/health.h"
#include "server/app/io_thread.h"
#include "server/app/websocket_endpoints.h"
#include "server/auth/auth_service.h"
#include "server/core/core_services.h"
#include "server/core/mission_control.h"
#include "server/link/link_registry.h"
#include "server/link/link_service.h"
#include "server/live/live_display.h"
#include "server/live/live_publisher.h"
#include "server/net/http_session.h"
#include "server/workers/planning_worker.h"
#include "server/workers/site_3d.h"
#include "server/workers/slam_worker.h"
#include "server/workers/vision_worker.h"
#include "storage/station_store.h"

namespace canary::server {

class Station : public HttpApplication,
                public std::enable_shared_from_this<Station> {
 public:
  Station(StationConfig config, storage::StationStore store,
          geo::LocalFrame frame, std::shared_ptr<AuthService> auth);
  ~Station() override;

  // The open and refused HTTP connections, and the HTTP sessions' refusals
  // (TLS handshakes, malformed requests, read timeouts), on /api/health.
  // Call before Start.
  void ShowNetCounters(std::shared_ptr<const ConnectionLimit> limit,
                       std::shared_ptr<const HttpCounters> counters) {
    connection_limit_ = std::move(limit);
    http_counters_ = std::move(counters);
  }
  // Starts the pipeline thread and its timers.
  void Start();
  // Thread-safe. Closes every WebSocket with "going away" and stops timers.
  void BeginShutdown();
  // WebSockets still open (for the shutdown grace period).
  std::size_t open_websockets() const { return links_.open(); }
  // Joins the pipeline thread and checkpoints the database. Call after the
  // network threads have stopped.
  void Stop();

  // HttpApplication (network threads). Every /api/ request is matched
  // against ApiRoutes() and its access checked (session, role, CSRF token,
  // origin) here, before any handler runs.
  void HandleApi(const HttpRequest& request, const std::string& remote,
                 std::function<void(HttpResponse)> respond) override {
    api_->Handle(request, remote, std::move(respond));
  }
  std::optional<HttpResponse> CheckFileAccess(
      const HttpRequest& request) override {
    return api_->CheckFileAccess(request);
  }
  // To both WebSocket endpoints (server/app/websocket_endpoints.h).
  void HandleUpgrade(AnyStream&& stream, HttpRequest request) override;

 private:
  void FlushRobots();
  void FlushTiles();
  void BroadcastStats();
  // The timers' work (pipeline thread).
  void RobotsTick();
  void TilesTick();
  void StatsTick();
  void CancelTimers();  // Any thread.
  nlohmann::json HealthJson() const;

  const StationConfig config_;
  const std::shared_ptr<AuthService> auth_;
  std::shared_ptr<const ConnectionLimit> connection_limit_;
  std::shared_ptr<const HttpCounters> http_counters_;
  const bool tls_ = !config_.tls_cert_path.empty();  // The port serves TLS.
  const SystemClock clock_;
  const std::chrono::steady_clock::time_point started_ =
      std::chrono::steady_clock::now();

  // Runs every handler of the pipeline-thread state below.
  IoThread pipeline_{"pipeline handler"};
  // Logins and account changes: Argon2id takes ~0.1 s and 64 MiB, so they
  // run one at a time, off the network and pipeline threads, with a
  // bounded queue (server/api/api_router.h).
  IoThread accounts_{"account handler"};
  PeriodicTimer robots_timer_, tiles_timer_, stats_timer_;
  std::atomic<bool> shutting_down_{false};

  // Open WebSockets of both kinds, the limits before authentication, the
  // hello deadline (server/link; thread-safe).
  LinkRegistry links_;

  // Pipeline-thread state.
  // The database, the gas maps and sensors, the alarms, a reading's
  // pipeline, the site frame, the commands (server/core/core_services.h).
  std::optional<CoreServices> core_;
  LiveFeed live_;  // The dashboards (server/live).
  // What they are shown of the services' events (server/live).
  LiveDisplay display_{&live_};
  // What they are sent, and when (server/live/live_publisher.h).
  std::optional<LivePublisher> publisher_;
  // The robots of this run, where each is, their scans, clouds, stereo
  // frames and gas, every frame's handler (server/link/link_service.h).
  // Made after the workers its mapping feeds.
  std::optional<LinkService> link_;
  std::unique_ptr<class TrafficCapture> capture_;
  // /robot and /live on the network threads (made last in the
  // constructor: it reaches the link handler and the live publisher).
  std::optional<WebSocketEndpoints> endpoints_;
  // Calibrations and sensor events from the database when they changed
  // (canary-calibrate writes beside the station); pipeline thread.
  void ReloadSensorRecords();
  // Records, sends and shows a command ("storage_error" if it could not be
  // recorded: then nothing is sent).
  Result<storage::CommandRecord> IssueCommand(
      RobotState& robot, const robot_link::CommandArgs& args,
      const Actor& actor);
  // A new planning map: to the dashboards, then to mission control.
  void OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map);
  // An operator's command: refused when the robot is not connected; it
  // ends the station's mission of that robot (but set_thresholds).
  Result<storage::CommandRecord> OperatorCommand(
      const std::string& robot, const robot_link::CommandArgs& args,
      const Actor& actor);
  // Goals, exploration, plans and their watchdogs (pipeline thread; made in
  // the constructor, after the planning worker it posts to).
  std::optional<MissionControl> missions_;
  // The site map's version: rises when its tiles change.
  uint64_t site_map_version_ = 0;
  StationCounters counters_;
  // Every /api/ handler and the router before them (server/api).
  std::optional<ApiService> api_;
  // Depth clouds, 3D tracks and gas: thread-safe, its own worker.
  std::unique_ptr<Site3d> site3d_;
  // SURF stereo and the visual feature map: its own worker.
  std::unique_ptr<VisionWorker> vision_;
  // Declared last: it stops first (in Stop), before the state its jobs'
  // answers touch.
  std::unique_ptr<PlanningWorker> planning_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_STATION_H_
