// Station: the layers' services made and joined, started and stopped; the
// timers' work; commands issued for operators and mission control; the
// /api/health body's sources.
#include "server/app/station.h"

#include <boost/asio/post.hpp>
#include <boost/beast/websocket.hpp>

#include "common/logging.h"
#include "common/time.h"
#include "robot-link/protocol/codec.h"
#include "server/app/traffic_capture.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace websocket = boost::beast::websocket;
using Json = nlohmann::json;

Station::Station(StationConfig config, storage::StationStore store,
                 geo::LocalFrame frame, std::shared_ptr<AuthService> auth)
    : config_(std::move(config)),
      auth_(std::move(auth)),
      // Robot frames at most 10 Hz per robot, however fast odometry comes.
      robots_timer_(pipeline_.context(), std::chrono::milliseconds(100),
                    [this] { RobotsTick(); }),
      tiles_timer_(pipeline_.context(), std::chrono::milliseconds(500),
                   [this] { TilesTick(); }),
      stats_timer_(pipeline_.context(), std::chrono::seconds(2),
                   [this] { StatsTick(); }),
      links_(config_.links) {
  site3d_ = std::make_unique<Site3d>();
  vision_ = std::make_unique<VisionWorker>();
  core_.emplace(
      CoreOptions{config_.db_path, config_.gas_maps, config_.gas_sensors,
                  config_.thresholds, config_.site_fit},
      std::move(store), frame, &clock_, &display_, site3d_.get(), vision_.get(),
      CoreServices::Hooks{.slam_pose_at =
                              [this](const std::string& id, double t_s) {
                                return link_->robots.SlamPoseAt(id, t_s);
                              },
                          .later =
                              [this](std::function<void()> work) {
                                net::post(pipeline_.context(), std::move(work));
                              },
                          .send_command =
                              [this](const storage::CommandRecord& c) {
                                return link_->handler.SendCommand(c);
                              },
                          .command_changed =
                              [this](const storage::CommandRecord& c) {
                                missions_->OnCommand(c);
                              }});
  if (!config_.capture_path.empty()) {
    auto capture = TrafficCapture::Open(config_.capture_path);
    if (!capture) throw std::runtime_error(capture.error().message);
    capture_ = std::move(capture.value());
    CANARY_LOG(Info) << "capturing robot-link traffic to "
                     << config_.capture_path;
  }
  if (auto planner = mapping::MakePathPlanner(config_.missions.planner);
      !planner) {
    throw std::runtime_error(planner.error().message);
  }
  planning_ = std::make_unique<PlanningWorker>(
      config_.missions, [this](const PlanningWorker::Map& map) {
        // JSON for the dashboard's layers, made here, off the pipeline.
        api_->SetPlanningMap(*map, planning_->counters().last_build_s.load());
        net::post(pipeline_.context(), [this, map] { OnPlanningMap(map); });
      });
  missions_.emplace(
      config_.missions, planning_.get(), &clock_,
      MissionControl::Hooks{
          [this](const std::string& robot) {
            return link_->robots.MissionRobotOf(robot);
          },
          [this](const std::string& robot, const robot_link::CommandArgs& args,
                 const std::string& actor) -> Result<int64_t> {
            RobotState* r = link_->robots.Find(robot);
            if (r == nullptr) {
              return MakeError("unknown_robot", "no robot '" + robot + "'");
            }
            auto c = IssueCommand(*r, args, {actor, "station"});
            if (!c) return Unexpected{c.error()};
            return c->id;
          },
          [this](const Mission& m) { display_.ShowMission(m); },
          [this](const MissionOperator& by, const Mission& m) {
            auth_->Audit({by.name, by.remote}, "mission", m.robot, "ok",
                         MissionModeName(m.mode), m.started);
          },
          [this](const Mission& m) {
            core_->MissionStarted(m.robot, m.started);
          },
          [this](const std::string& robot) { core_->MissionEnded(robot); },
          [this](const GasAvoidanceRequest& request) {
            return core_->gas_maps.Avoidance(request,
                                             config_.missions.gas_sigmas);
          },
          [this](std::function<void()> fn) {
            net::post(pipeline_.context(), std::move(fn));
          }});
  link_.emplace(
      LinkServiceOptions{
          {config_.pose_fusion, config_.slam_enabled, config_.site_fit.enabled},
          {config_.grid},
          {},
          CANARY_VERSION},
      LinkService::Deps{
          .core = &*core_,
          .links = &links_,
          .clock = &clock_,
          .site3d = site3d_.get(),
          .vision = vision_.get(),
          .display = &display_,
          .sending =
              [this](uint64_t session_id, const std::string& text) {
                if (capture_) capture_->RecordText(false, session_id, text);
              },
          .shed_scan = [this] { return endpoints_->shed_this_scan(); }});
  publisher_.emplace(
      LivePublisherOptions{},
      LivePublisher::Deps{&live_, &link_->robots, &link_->mapping.grid(),
                          &core_->alarms, &core_->store, &core_->health,
                          &*missions_, &core_->site_frame, &clock_,
                          CANARY_VERSION, config_.grid, config_.thresholds,
                          [this](const RobotState& r) {
                            return core_->gas_sensors.RobotSensors(
                                r.view.id, ToUnixSeconds(clock_.Now()));
                          }});
  display_.set_publisher(&*publisher_);
  api_.emplace(ApiService::Deps{
      .core = &*core_,
      .missions = &*missions_,
      .mission_options = &config_.missions,
      .site3d = site3d_.get(),
      .vision = vision_.get(),
      .grid = &link_->mapping.grid(),
      .auth = auth_.get(),
      .clock = &clock_,
      .tls = tls_,
      .pipeline = &pipeline_.context(),
      .accounts = &accounts_.context(),
      .robots = &link_->robots,
      .display = &display_,
      .sensor_records_changed = [this] { ReloadSensorRecords(); },
      .issue_command =
          [this](const std::string& id, const robot_link::CommandArgs& args,
                 const Actor& actor) {
            return OperatorCommand(id, args, actor);
          },
      .apply_visual_pose =
          [this](const std::string& robot, const mapping::Pose2D& seen,
                 double frame_t_s) {
            return link_->mapping.ApplyVisualPose(robot, seen, frame_t_s);
          },
      .health_json = [this] { return HealthJson(); }});
  endpoints_.emplace(WebSocketEndpoints::Deps{
      auth_.get(), tls_, &links_, &pipeline_.context(), &shutting_down_,
      capture_.get(), &link_->robots, &live_, &*publisher_, &link_->handler});
}

void Station::HandleUpgrade(AnyStream&& socket, HttpRequest request) {
  // The sessions hold the endpoints as a part of the station: it lives as
  // long as they do.
  endpoints_->HandleUpgrade(
      std::shared_ptr<WebSocketHandler>(shared_from_this(), &*endpoints_),
      std::move(socket), std::move(request));
}

Station::~Station() { Stop(); }

void Station::Start() {
  // The sensor records (a second connection on the file), the site frame,
  // the feature map, the last run's unanswered commands.
  if (auto st = core_->Load(); !st)
    throw std::runtime_error(st.error().message);
  api_->set_sensor_store(&*core_->sensor_store);
  if (config_.slam_enabled) {
    SlamWorkerOptions options = config_.slam;
    options.slam.grid = config_.grid;
    link_->StartSlam(options, [this](std::function<void()> work) {
      net::post(pipeline_.context(), std::move(work));
    });
  }
  robots_timer_.Start();
  tiles_timer_.Start();
  stats_timer_.Start();
  accounts_.Start();
  pipeline_.Start();
}

void Station::RobotsTick() {
  core_->alarms.RetryUnstored();
  link_->handler.SendAcks();
  publisher_->RobotTick();  // Slower while the dashboards cannot keep up.
  missions_->Tick();
  link_->handler.SendTimeSyncs();
}

void Station::TilesTick() {
  FlushTiles();
  core_->readings.Flush();
}

void Station::StatsTick() {
  link_->handler.CloseSilentLinks();
  endpoints_->CloseEndedDashboards(clock_.Now());
  core_->commands.Expire([this](const std::string& id) {
    const RobotState* robot = link_->robots.Find(id);
    return robot != nullptr && robot->session_id != 0;
  });
  publisher_->ResyncLagging();
  publisher_->AdaptRobotRate();
  BroadcastStats();
  core_->SaveFeatureMap(false);
  ReloadSensorRecords();
}

void Station::CancelTimers() {
  robots_timer_.Cancel();
  tiles_timer_.Cancel();
  stats_timer_.Cancel();
}

void Station::BeginShutdown() {
  if (shutting_down_.exchange(true)) return;
  CancelTimers();
  net::post(pipeline_.context(), [this] {
    FlushRobots();  // Last robot and map state to dashboards.
    FlushTiles();   // Last map state to dashboards before they go.
  });
  const auto open = links_.Open();
  for (auto& s : open)
    s->Close(websocket::close_code::going_away, "station shutting down");
  CANARY_LOG(Info) << "shutting down: closing " << open.size()
                   << " websocket(s)";
}

void Station::Stop() {
  if (site3d_) site3d_->Stop();
  if (vision_) vision_->Stop();
  if (link_) link_->StopSlam();      // Its updates post to the pipeline.
  if (planning_) planning_->Stop();  // So do its answers.
  accounts_.Stop();
  if (!pipeline_.running()) return;
  shutting_down_ = true;
  CancelTimers();
  net::post(pipeline_.context(), [this] {
    core_->SaveFeatureMap(true);
    core_->readings.Flush();
    if (auto s = core_->store.Checkpoint(); !s) {
      CANARY_LOG(Error) << "database checkpoint failed: " << s.error().message;
    } else {
      CANARY_LOG(Info) << "database flushed";
    }
  });
  pipeline_.Stop();
}

void Station::FlushRobots() {
  core_->alarms.RetryUnstored();
  link_->handler.SendAcks();
  publisher_->FlushRobots();
}

void Station::FlushTiles() {
  if (publisher_->FlushTiles()) ++site_map_version_;
  // The planner gets a copy now and then (workers/planning_worker.h).
  planning_->OfferMap(link_->mapping.grid(), site_map_version_,
                      clock_.SteadyNow());
}

void Station::BroadcastStats() {
  counters_.live_frames_dropped = live_.dropped_frames();
  publisher_->BroadcastStats(HealthJson());
}

Json Station::HealthJson() const {
  return server::HealthJson(
      {&counters_, &*core_, &*link_, &api_->counters(), &*missions_,
       planning_.get(), config_.missions.planner, link_->slam.get(),
       auth_.get(), connection_limit_.get(), http_counters_.get(), &links_,
       site3d_->Health(), vision_->Health(), live_.size(),
       std::chrono::duration<double>(clock_.SteadyNow() - started_).count(),
       10.0 / publisher_->robot_tick_divisor()});
}

void Station::OnPlanningMap(std::shared_ptr<const mapping::PlanningMap> map) {
  display_.ShowPlanningMap(*map);
  missions_->OnPlanningMap(std::move(map));
}

Result<storage::CommandRecord> Station::OperatorCommand(
    const std::string& id, const robot_link::CommandArgs& args,
    const Actor& actor) {
  RobotState& robot = *link_->robots.Find(id);  // Known: the API checked first.
  if (!robot.connected()) {
    return MakeError(
        "robot_not_connected",
        "robot '" + id + "' is not connected; the command was not sent");
  }
  auto c = IssueCommand(robot, args, actor);
  if (c && c->command != "set_thresholds") {
    missions_->OperatorCommanded(
        id, c->command + " (#" + std::to_string(c->id) + ")");
  }
  return c;
}

Result<storage::CommandRecord> Station::IssueCommand(
    RobotState& robot, const robot_link::CommandArgs& args,
    const Actor& actor) {
  auto c = core_->commands.Issue(robot.view.id, args, actor.name);
  if (!c) {
    auth_->Audit(
        actor, "command", robot.view.id, "failed",
        std::string(robot_link::CommandName(args)) + ": " + c.error().message,
        Now());
    return c;
  }
  auth_->Audit(
      actor, "command", c->robot, "ok",
      "#" + std::to_string(c->id) + " " + c->command + " " + c->args_json,
      c->created);
  display_.ShowCommand(*c);
  return c;
}

void Station::ReloadSensorRecords() {
  if (!core_->ReloadSensorRecords()) return;
  for (auto& [id, r] : link_->robots) r.dirty = true;  // Panels show it.
}

}  // namespace canary::server
