#include "server/app/station.h"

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
#include "server/app/traffic_capture.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;

namespace {

constexpr std::size_t kMaxRobots = 64;
constexpr int64_t kSnapshotCommands = 100;
constexpr std::size_t kMaxTrajectoryPoints = 50'000;
constexpr std::size_t kSnapshotTrajectoryPoints = 5'000;
constexpr double kTrajectoryStepM = 0.05;
// A SLAM update that moves a past trail point this far redraws the trail.
constexpr double kTrailRedrawM = 0.05;
constexpr std::size_t kTilesPerFrame = 32;
constexpr auto kHelloTimeout = std::chrono::seconds(10);
constexpr std::size_t kMaxGasesPerRobot = 16;
constexpr std::size_t kMaxGasSensorsPerRobot = 32;
// Gas readings above this height (a UAV's) go to the 3D gas map only.
constexpr double kGroundGasMaxHeightM = 1.0;
// Faster than any ground robot or small UAV: odometry implying it is corrupt.
constexpr double kMaxPlausibleSpeedMps = 50.0;
constexpr auto kTimeSyncPeriod = std::chrono::seconds(5);
// Gas readings per robot kept for SLAM corrections of the past.
constexpr std::size_t kMaxPlacedGas = 200'000;
// Corrections of a boot loaded after a station restart.
constexpr int64_t kCorrectionsLoaded = 100'000;
// At most one ack per link in this time (docs/robot-link.md § 3.7): the
// robots tick is 100 ms, but a tick's work varies, so it alone does not
// space them.
constexpr auto kMinAckInterval = std::chrono::milliseconds(100);
// Scans queued for the pipeline beyond which older ones are shed (~20 ms of
// mapping work at 300 us a scan).
constexpr int kMaxQueuedScans = 64;
// Robot links before their hello is accepted: a hello fits 64 KiB.
constexpr std::size_t kPreAuthMaxMessageBytes = 64 * 1024;
constexpr int kPreAuthMessagesInFlight = 2;
constexpr std::size_t kMaxUnauthenticatedLinks = 32;
// WebSockets from one address (a NAT gateway may front a whole fleet).
constexpr std::size_t kMaxWebSocketsPerAddress = 64;

// Beast 1.74 has its own string_view.
std::string_view Sv(beast::string_view s) { return {s.data(), s.size()}; }

std::string KindName(RobotKind k) {
  return k == RobotKind::kUav ? "uav" : "ugv";
}

// Every n-th point, so a long trajectory still goes out in one frame.
std::vector<std::array<double, 2>> Decimate(
    const std::vector<std::array<double, 2>>& in, std::size_t max_points) {
  if (in.size() <= max_points) return in;
  std::vector<std::array<double, 2>> out;
  const double step =
      static_cast<double>(in.size()) / static_cast<double>(max_points);
  for (std::size_t i = 0; i < max_points; ++i) {
    out.push_back(in[static_cast<std::size_t>(i * step)]);
  }
  out.push_back(in.back());
  return out;
}

Json PointsJson(const std::vector<std::array<double, 2>>& points) {
  Json arr = Json::array();
  for (const auto& p : points) {
    arr.push_back(
        {std::round(p[0] * 1000) / 1000, std::round(p[1] * 1000) / 1000});
  }
  return arr;
}

// Whether the request's Origin is this station (as the browser reached it),
// with only the scheme this station serves: on a TLS port an http:// origin
// is somebody else's.
bool SameOrigin(const HttpRequest& request, bool tls) {
  const auto origin = request[http::field::origin];
  const std::string host(request[http::field::host]);
  return origin == (tls ? "https://" : "http://") + host;
}

// Answers an upgrade request with 'response' instead, then closes.
void RefuseUpgrade(AnyStream&& any, HttpResponse response) {
  SetSecurityHeaders(response);
  auto res = std::make_shared<HttpResponse>(std::move(response));
  auto stream = std::make_shared<AnyStream>(std::move(any));
  stream->next_layer().expires_after(std::chrono::seconds(10));
  http::async_write(*stream, *res,
                    [stream, res](beast::error_code, std::size_t) {
                      beast::error_code ec;
                      stream->next_layer().socket().shutdown(
                          net::ip::tcp::socket::shutdown_send, ec);
                    });
}

// An alarm id from a path segment: decimal digits only.
std::optional<int64_t> ParseAlarmId(const std::string& text) {
  if (text.empty() || text.size() > 18 ||
      text.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return std::stoll(text);
}

// TUM RGB-D benchmark format: "timestamp tx ty tz qx qy qz qw" per line,
// Unix seconds of the robot's clock (as in its own logs, so it lines up with
// them and with any ground truth it records), metres, the yaw as a
// quaternion about z.
std::string TumTrajectory(const std::vector<mapping::StampedPose>& poses) {
  std::ostringstream out;
  out << "# canary SLAM trajectory: site frame, metres; timestamps from the "
         "robot's clock\n# timestamp tx ty tz qx qy qz qw\n";
  out << std::fixed;
  for (const auto& p : poses) {
    out << std::setprecision(6) << p.t_s << " " << std::setprecision(4)
        << p.pose.x_m << " " << p.pose.y_m << " 0 0 0 " << std::setprecision(6)
        << std::sin(p.pose.yaw_rad / 2) << " " << std::cos(p.pose.yaw_rad / 2)
        << "\n";
  }
  return std::move(out).str();
}

// East-north-up at 'origin' (start-up: the configured origin was checked).
// The pose at t_s on a SLAM trajectory (robot clock, s), between its
// nodes; nullopt outside it, or where its nodes around t_s are more than
// max_gap_s apart. O(log n).
std::optional<mapping::Pose2D> PoseOnTrajectory(
    const std::vector<mapping::StampedPose>& trajectory, double t_s,
    double max_gap_s = std::numeric_limits<double>::infinity()) {
  if (trajectory.empty() || !(t_s >= trajectory.front().t_s) ||
      t_s > trajectory.back().t_s) {
    return std::nullopt;
  }
  auto it = std::lower_bound(
      trajectory.begin(), trajectory.end(), t_s,
      [](const mapping::StampedPose& p, double t) { return p.t_s < t; });
  if (it == trajectory.begin()) return it->pose;
  const auto& a = *(it - 1);
  const auto& b = *it;
  const double span = b.t_s - a.t_s;
  if (span > max_gap_s) return std::nullopt;
  return mapping::Interpolate(a.pose, b.pose,
                              span > 0 ? (t_s - a.t_s) / span : 0);
}

// Gas readings follow SLAM corrections beyond this; alarms beyond
// kAlarmMoveM (each move is a database write and a dashboard frame).
constexpr double kGasReadingMoveM = 0.05;
constexpr double kAlarmMoveM = 0.25;

}  // namespace

Station::Station(StationConfig config, storage::StationStore store,
                 geo::LocalFrame frame, std::shared_ptr<AuthService> auth)
    : config_(std::move(config)),
      auth_(std::move(auth)),
      pipeline_guard_(pipeline_.get_executor()),
      auth_worker_guard_(auth_worker_.get_executor()),
      robots_timer_(pipeline_),
      tiles_timer_(pipeline_),
      stats_timer_(pipeline_),
      store_(std::move(store)),
      grid_(config_.grid),
      odometry_map_(config_.grid),
      gas_maps_(config_.gas_maps),
      gas_sensors_(config_.gas_sensors) {
  alarms_.emplace(
      AlarmBookOptions{}, &store_, &storage_health_,
      AlarmBook::Hooks{
          [this](const storage::AlarmRecord& a, AlarmBook::Shown how,
                 bool stored, bool must_deliver) {
            Json j = AlarmJson(a);
            j["stored"] = stored;  // Refused by the database: shown, flagged.
            if (!stored) j["id"] = nullptr;
            Broadcast(Dump({{"type", how == AlarmBook::Shown::kRaised
                                         ? "alarm"
                                         : "alarm_update"},
                            {"alarm", std::move(j)}}),
                      must_deliver);
          },
          [this](const storage::AlarmRecord& a) {
            // Its lifecycle goes on from here (still open: the row says
            // active).
            gas_alarms_->StoredLate(a);
          }});
  readings_.emplace(ReadingsRecorderOptions{}, &store_, &storage_health_);
  gas_alarms_.emplace(config_.thresholds, &*alarms_, &store_, &storage_health_);
  site_frame_.emplace(
      config_.site_fit, frame, &store_, &clock_,
      SiteFrameService::Hooks{
          [this](const std::string& id, double t_s) {
            const auto robot = robots_.find(id);
            return robot == robots_.end()
                       ? std::nullopt
                       : PoseOnTrajectory(robot->second.slam_trajectory, t_s);
          },
          [this](const geo::LocalFrame& tie) {
            alarms_->ForEachInMemory([&](storage::AlarmRecord& a) {
              if (a.georef == "site_frame") PlaceInWgs84(tie, a);
            });
          },
          [this] {
            net::post(pipeline_,
                      [this] { site_frame_->ContinueRegeoreference(); });
          },
          [this] {
            // Every dashboard: the new tie and the alarms' new positions.
            for (const auto& [id, weak] : live_) {
              if (auto s = weak.lock()) SendLiveSnapshot(s);
            }
          },
          [this](const std::string& message) {
            storage_health_.Failed(message);
          }});
  commands_.emplace(
      CommandTrackerOptions{}, &store_, &clock_,
      CommandTracker::Hooks{
          [this](const storage::CommandRecord& c) {
            const auto robot = robots_.find(c.robot);
            if (robot == robots_.end()) return false;
            auto session = robot->second.session.lock();
            auto args = robot_link::DecodeCommandArgs(c.command, c.args_json);
            // Stored by us from decoded args: a decode failure cannot happen.
            if (!session || !args) return false;
            SendToRobot(session,
                        robot_link::EncodeCommand(
                            {std::to_string(c.id), *args, c.created}),
                        /*must_deliver=*/true);
            counters_.commands_sent++;
            return true;
          },
          [this](const storage::CommandRecord& c) {
            Broadcast(Dump({{"type", "command"}, {"command", CommandJson(c)}}),
                      true);
            OnMissionCommand(c);
          },
          [this](const std::string& message) {
            storage_health_.Failed(message);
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
  site3d_ = std::make_unique<Site3d>();
  vision_ = std::make_unique<VisionWorker>();
  planning_ = std::make_unique<PlanningWorker>(
      config_.missions, [this](const PlanningWorker::Map& map) {
        // JSON for the dashboard's layers, made here, off the pipeline.
        auto json = std::make_shared<const std::string>(Dump(PlanningMapJsonOf(
            *map, planning_->counters().last_build_s.load())));
        {
          MutexLock lock(planning_json_mutex_);
          planning_json_ = std::move(json);
        }
        net::post(pipeline_, [this, map] { OnPlanningMap(map); });
      });
}

Station::~Station() { Stop(); }

void Station::Start() {
  // The gas sensors' calibrations and readings: a second connection on the
  // station's file, like the accounts'.
  if (auto sensors = storage::SensorStore::Open(config_.db_path); !sensors) {
    throw std::runtime_error("cannot open the sensor records in " +
                             config_.db_path + ": " + sensors.error().message);
  } else {
    sensor_store_.emplace(std::move(*sensors));
    readings_->set_readings_store(&*sensor_store_);
  }
  ReloadSensorRecords();
  if (auto map = store_.LoadFeatureMap(); !map) {
    CANARY_LOG(Warning) << "could not read the visual feature map: "
                        << map.error().message;
  } else if (map->has_value()) {
    if (auto st = vision_->LoadMap(**map); !st) {
      CANARY_LOG(Warning) << "the saved visual feature map is unusable: "
                          << st.error().message;
    } else {
      CANARY_LOG(Info) << "visual feature map: " << vision_->landmark_count()
                       << " landmarks from the database";
    }
  }
  site_frame_->Load();
  if (auto n = store_.ExpireUnansweredCommands(
          Now(), "the station stopped before the robot answered");
      n && *n > 0) {
    CANARY_LOG(Warning) << *n
                        << " command(s) sent by the last run were never "
                           "answered: marked timeout";
  }
  if (config_.slam_enabled) {
    SlamWorkerOptions options = config_.slam;
    options.slam.grid = config_.grid;
    slam_ = std::make_unique<SlamWorker>(options, [this](SlamUpdate update) {
      net::post(pipeline_, [this, u = std::make_shared<SlamUpdate>(
                                      std::move(update))]() mutable {
        ApplySlamUpdate(std::move(*u));
      });
    });
  }
  ScheduleTimers();
  auth_thread_ = std::thread([this] {
    while (true) {
      try {
        auth_worker_.run();
        break;
      } catch (const std::exception& e) {
        CANARY_LOG(Error) << "account handler failed: " << e.what();
      }
    }
  });
  pipeline_thread_ = std::thread([this] {
    // A handler that throws must not take the station down: log and go on.
    while (true) {
      try {
        pipeline_.run();
        break;
      } catch (const std::exception& e) {
        CANARY_LOG(Error) << "pipeline handler failed: " << e.what();
      }
    }
  });
}

void Station::ScheduleTimers() {
  RobotsTick();
  TilesTick();
  StatsTick();
}

void Station::RobotsTick() {
  // Robot frames at most 10 Hz per robot, however fast odometry comes. The
  // timer is re-armed before the work, so a failing flush cannot stop it.
  robots_timer_.expires_after(std::chrono::milliseconds(100));
  robots_timer_.async_wait([this](beast::error_code ec) {
    if (ec || shutting_down_) return;
    RobotsTick();
    FlushRobots();
    TrackMissions();
    SendTimeSyncs();
  });
}

void Station::TilesTick() {
  tiles_timer_.expires_after(std::chrono::milliseconds(500));
  tiles_timer_.async_wait([this](beast::error_code ec) {
    if (ec || shutting_down_) return;
    TilesTick();
    FlushTiles();
    readings_->Flush();
  });
}

void Station::StatsTick() {
  stats_timer_.expires_after(std::chrono::seconds(2));
  stats_timer_.async_wait([this](beast::error_code ec) {
    if (ec || shutting_down_) return;
    StatsTick();
    CloseSilentLinks();
    CloseEndedDashboardSessions();
    commands_->Expire([this](const std::string& id) {
      const auto robot = robots_.find(id);
      return robot != robots_.end() && robot->second.session_id != 0;
    });
    ResyncLaggingDashboards();
    BroadcastStats();
    SaveFeatureMap(false);
    ReloadSensorRecords();
  });
}

void Station::BeginShutdown() {
  if (shutting_down_.exchange(true)) return;
  net::post(pipeline_, [this] {
    robots_timer_.cancel();
    tiles_timer_.cancel();
    stats_timer_.cancel();
    FlushRobots();  // Last robot and map state to dashboards.
    FlushTiles();   // Last map state to dashboards before they go.
  });
  std::vector<std::shared_ptr<WebSocketSession>> open;
  {
    MutexLock lock(sessions_mutex_);
    for (auto& [id, weak] : sessions_) {
      if (auto s = weak.lock()) open.push_back(std::move(s));
    }
  }
  for (auto& s : open)
    s->Close(websocket::close_code::going_away, "station shutting down");
  CANARY_LOG(Info) << "shutting down: closing " << open.size()
                   << " websocket(s)";
}

std::size_t Station::open_websockets() const {
  MutexLock lock(sessions_mutex_);
  std::size_t n = 0;
  for (const auto& [id, weak] : sessions_) n += weak.expired() ? 0 : 1;
  return n;
}

void Station::Stop() {
  if (site3d_) site3d_->Stop();
  if (vision_) vision_->Stop();
  if (slam_) slam_->Stop();          // Its updates post to the pipeline.
  if (planning_) planning_->Stop();  // So do its answers.
  if (auth_thread_.joinable()) {
    auth_worker_guard_.reset();
    auth_thread_.join();
  }
  if (!pipeline_thread_.joinable()) return;
  shutting_down_ = true;
  // Timers are not thread-safe: cancel them on the pipeline thread.
  net::post(pipeline_, [this] {
    robots_timer_.cancel();
    tiles_timer_.cancel();
    stats_timer_.cancel();
    SaveFeatureMap(true);
    readings_->Flush();
    if (auto s = store_.Checkpoint(); !s) {
      CANARY_LOG(Error) << "database checkpoint failed: " << s.error().message;
    } else {
      CANARY_LOG(Info) << "database flushed";
    }
  });
  pipeline_guard_.reset();
  pipeline_thread_.join();
}

// ---------------------------------------------------------------- sessions

void Station::HandleUpgrade(AnyStream&& socket, HttpRequest request) {
  std::string target(request.target());
  if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
  WebSocketLimits limits;
  ChannelKind kind;
  if (target == "/robot") {
    kind = ChannelKind::kRobot;
    // Until it has authenticated, a link gets small frames and little work
    // in flight: nobody can make the station hold 32 x 4 MiB for a link that
    // will be refused. After the welcome, frames up to 4 MiB (binary sensor
    // data) are read and answered (Grant); the codec refuses text over its
    // own limit with an error frame. Larger frames close the link (1009).
    limits.max_message_bytes = kPreAuthMaxMessageBytes;
    limits.max_messages_in_flight = kPreAuthMessagesInFlight;
    limits.max_queued_frames = 256;
    limits.max_queued_bytes = 1 << 20;
    limits.idle_timeout_s = 10;  // Operators must see a lost robot quickly.
  } else if (target == "/live") {
    kind = ChannelKind::kLive;
    limits.max_message_bytes = 4096;
    // The snapshot of a large site is must-deliver and must fit.
    limits.max_queued_bytes = 64 << 20;
  }
  // Browsers send Origin and let any page open a WebSocket anywhere, so a
  // page in the operator's browser could pose as a robot or read the feed.
  // Robots send no Origin; dashboards must come from this station.
  std::string refusal;
  if (target != "/robot" && target != "/live") {
    refusal = "no WebSocket at " + target;
  } else if (const auto origin = request[http::field::origin];
             !origin.empty()) {
    if (target == "/robot" || !SameOrigin(request, tls_)) {
      refusal = "WebSocket from origin '" + std::string(origin) + "' refused";
      CANARY_LOG(Warning) << refusal;
    }
  }
  std::optional<Identity> viewer;
  if (refusal.empty() && kind == ChannelKind::kLive) {
    viewer = auth_->Authenticate(Sv(request[http::field::cookie]), Now());
    if (!viewer) {
      return RefuseUpgrade(
          std::move(socket),
          ErrorResponse(http::status::unauthorized, "unauthenticated",
                        "log in first (POST /api/login)", request.version(),
                        false));
    }
  }
  if (!refusal.empty()) {
    const bool known = target == "/robot" || target == "/live";
    return RefuseUpgrade(
        std::move(socket),
        ErrorResponse(known ? http::status::forbidden : http::status::not_found,
                      known ? "forbidden" : "not_found", refusal,
                      request.version(), false));
  }
  refusal = ConnectionLimitRefusal(socket.RemoteAddress(), kind);
  if (!refusal.empty()) {
    CANARY_LOG(Warning) << "WebSocket refused: " << refusal;
    return RefuseUpgrade(
        std::move(socket),
        ErrorResponse(http::status::service_unavailable, "too_many_connections",
                      refusal, request.version(), false));
  }
  if (shutting_down_) return;  // Dropping the socket refuses the upgrade.
  auto session = std::make_shared<WebSocketSession>(std::move(socket), kind,
                                                    shared_from_this(), limits);
  if (viewer) session->set_principal(viewer->session_sha256);
  session->Run(std::move(request));
}

std::string Station::ConnectionLimitRefusal(const std::string& ip,
                                            ChannelKind kind) const {
  MutexLock lock(sessions_mutex_);
  if (kind == ChannelKind::kRobot &&
      unauthenticated_.size() >= kMaxUnauthenticatedLinks) {
    return "too many robot links waiting for their hello (" +
           std::to_string(kMaxUnauthenticatedLinks) + ")";
  }
  std::size_t from_ip = 0;
  for (const auto& [id, weak] : sessions_) {
    auto s = weak.lock();
    if (!s) continue;
    const std::string& remote = s->remote();
    if (remote.compare(0, remote.rfind(':'), ip) == 0) from_ip++;
  }
  if (!ip.empty() && from_ip >= kMaxWebSocketsPerAddress) {
    return "too many WebSockets from " + ip + " (" +
           std::to_string(kMaxWebSocketsPerAddress) + ")";
  }
  return {};
}

void Station::OnOpen(const std::shared_ptr<WebSocketSession>& session) {
  {
    MutexLock lock(sessions_mutex_);
    sessions_[session->id()] = session;
    if (session->kind() == ChannelKind::kRobot)
      unauthenticated_.insert(session->id());
  }
  CANARY_LOG(Info) << (session->kind() == ChannelKind::kRobot ? "robot link"
                                                              : "dashboard")
                   << " connected from " << session->remote() << " (session "
                   << session->id() << ")";
  if (shutting_down_) {
    // Finished its handshake after the goodbyes went out.
    session->Close(websocket::close_code::going_away, "station shutting down");
    return;
  }
  if (session->kind() == ChannelKind::kLive) {
    net::post(pipeline_, [this, session] {
      live_[session->id()] = session;
      SendLiveSnapshot(session);
    });
  } else {
    net::post(pipeline_, [this, session] {
      awaiting_hello_[session->id()] = {session,
                                        std::chrono::steady_clock::now()};
    });
  }
}

void Station::OnClosed(uint64_t session_id, ChannelKind kind) {
  {
    MutexLock lock(sessions_mutex_);
    sessions_.erase(session_id);
    unauthenticated_.erase(session_id);
  }
  net::post(pipeline_, [this, session_id, kind] {
    awaiting_hello_.erase(session_id);
    if (kind == ChannelKind::kLive) {
      live_.erase(session_id);
      CANARY_LOG(Info) << "dashboard disconnected (session " << session_id
                       << ")";
      return;
    }
    auto it = robot_of_session_.find(session_id);
    if (it == robot_of_session_.end()) {
      CANARY_LOG(Info) << "robot link closed (session " << session_id
                       << "; it had not said hello or had been replaced)";
      return;
    }
    auto robot = robots_.find(it->second);
    if (robot != robots_.end() && robot->second.session_id == session_id) {
      robot->second.session_id = 0;
      robot->second.view.connected = false;
      robot->second.dirty = true;
      CANARY_LOG(Info) << "robot " << it->second << " disconnected";
    }
    robot_of_session_.erase(it);
  });
}

void Station::OnText(const std::shared_ptr<WebSocketSession>& session,
                     std::string text) {
  const Time received = Now();
  if (session->kind() == ChannelKind::kLive) {
    session->MessageDone();  // v0 dashboards only listen.
    return;
  }
  if (capture_) capture_->RecordText(true, session->id(), text);  // Redacts.
  // Decoding is pure and cheap next to the network work; do it here, keep the
  // pipeline for state.
  robot_link::FrameFacts facts;
  auto decoded = robot_link::Decode(text, &facts);
  const bool is_scan =
      decoded &&
      std::holds_alternative<robot_link::LaserScanMessage>(decoded->payload);
  if (is_scan) queued_scans_++;
  net::post(pipeline_, [this, session, decoded = std::move(decoded),
                        facts = std::move(facts), received, is_scan]() mutable {
    // Scans are the pipeline's costly work. With many queued behind this one
    // it is stale before it is mapped: shed it, so the newer scans and
    // every gas reading behind them do not wait (newest replaces oldest).
    shed_this_scan_ = is_scan && --queued_scans_ >= kMaxQueuedScans;
    MessageDoneGuard done{session};
    if (!decoded) {
      RejectUndecodable(session, decoded.error(), facts);
    } else {
      HandleRobotMessage(session, std::move(decoded.value()), received);
    }
  });
}

void Station::OnBinary(const std::shared_ptr<WebSocketSession>& session,
                       std::string bytes) {
  const Time received = Now();
  if (session->kind() == ChannelKind::kLive) {
    session->MessageDone();
    return;
  }
  if (capture_) capture_->RecordBinary(session->id(), bytes);
  robot_link::FrameFacts facts;
  auto decoded = robot_link::DecodeBinary(bytes, &facts);
  net::post(pipeline_, [this, session, decoded = std::move(decoded),
                        facts = std::move(facts), received]() mutable {
    shed_this_scan_ = false;
    MessageDoneGuard done{session};
    if (!decoded) {
      RejectUndecodable(session, decoded.error(), facts);
    } else {
      HandleRobotMessage(session, std::move(decoded.value()), received);
    }
  });
}

void Station::RejectUndecodable(
    const std::shared_ptr<WebSocketSession>& session, const Error& error,
    const robot_link::FrameFacts& facts) {
  // A sequenced message refused for its payload, under a whole envelope of
  // this link's robot, is decided: the ack covers it, so the robot does not
  // resend it forever. Nothing else moves the decided seq: an unsequenced,
  // unreadable or other-version frame carrying a high seq would make every
  // later message look like a resend (a warning dropped as a duplicate).
  if (facts.decides_seq && facts.seq) {
    auto bound = robot_of_session_.find(session->id());
    if (bound != robot_of_session_.end() && bound->second == facts.robot) {
      auto& robot = robots_.at(bound->second);
      if (*facts.seq > robot.last_seq) {
        robot.last_seq = *facts.seq;
      } else {
        // A resend of a message decided before: refused again, counted
        // as the duplicate it is.
        robot.view.duplicates++;
        counters_.duplicates_dropped++;
        robot.acked_seq = 0;
        return;
      }
    }
  }
  // A newer robot's message type: named after the sensor it came from,
  // when the hello listed that sensor with a type this station lacks.
  if (error.code == "unknown_type" && !facts.sensor_id.empty()) {
    auto bound = robot_of_session_.find(session->id());
    if (bound != robot_of_session_.end()) {
      for (const auto& s : robots_.at(bound->second).view.declared_sensors) {
        if (s.id == facts.sensor_id && !robot_link::IsKnownSensorType(s.type)) {
          return Reject(
              session,
              {"unknown_type", "sensor '" + s.id + "' is of type '" + s.type +
                                   "', which this station does not support: "
                                   "its '" +
                                   facts.type + "' messages are refused"},
              facts.seq);
        }
      }
    }
  }
  Reject(session, error, facts.seq);
}

void Station::Reject(const std::shared_ptr<WebSocketSession>& session,
                     const Error& error, std::optional<uint64_t> seq) {
  counters_.messages_rejected++;
  const uint64_t n = ++rejected_by_code_[error.code];
  // Per robot too, once the link has said who it is (robot_mismatch
  // excepted: it is not that robot's message).
  if (auto bound = robot_of_session_.find(session->id());
      bound != robot_of_session_.end()) {
    if (auto robot = robots_.find(bound->second); robot != robots_.end()) {
      robot->second.view.rejected_by_code[error.code]++;
    }
  }
  // A robot stuck sending garbage must not flood the log: the first ten of
  // each kind, then every thousandth (the counters have them all).
  if (n <= 10 || n % 1000 == 0) {
    CANARY_LOG(Warning) << "rejected message from " << session->remote() << ": "
                        << error.code << ": " << error.message
                        << (n > 10 ? " (" + std::to_string(n) + " so far)"
                                   : "");
  }
  SendToRobot(session, robot_link::EncodeError(error, seq),
              /*must_deliver=*/error.code == "auth_failed");
}

void Station::SendToRobot(const std::shared_ptr<WebSocketSession>& session,
                          std::string frame, bool must_deliver) {
  if (capture_) capture_->RecordText(false, session->id(), frame);
  session->Send(std::make_shared<const std::string>(std::move(frame)),
                must_deliver);
}

// ---------------------------------------------------------------- pipeline

void Station::HandleRobotMessage(
    const std::shared_ptr<WebSocketSession>& session,
    robot_link::RobotMessage message, Time received) {
  const auto& env = message.envelope;
  if (std::holds_alternative<robot_link::Hello>(message.payload)) {
    HandleHello(session, message, received);
    return;
  }
  auto bound = robot_of_session_.find(session->id());
  if (bound == robot_of_session_.end()) {
    return Reject(session, {"hello_required", "send hello before " + env.type},
                  env.seq);
  }
  if (bound->second != env.robot) {
    return Reject(
        session,
        {"robot_mismatch", "this link belongs to robot '" + bound->second +
                               "', not '" + env.robot + "'"},
        env.seq);
  }
  RobotState& robot = robots_.at(env.robot);
  if (!robot_link::IsSequenced(message.payload)) {
    robot.view.last_seen = received;
    if (const auto* reply =
            std::get_if<robot_link::TimeReply>(&message.payload)) {
      HandleTimeReply(robot, *reply, received);
    }
    return;  // Heartbeats only keep the link alive.
  }
  if (env.seq <= robot.last_seq) {
    // Already had it: a resend after a reconnect. Dropped quietly and
    // acknowledged again, so the robot can let it go.
    robot.view.duplicates++;
    counters_.duplicates_dropped++;
    robot.acked_seq = 0;
    return;
  }
  // Decided, whether accepted or refused: the ack covers it either way, so a
  // robot does not resend a message the station refuses.
  robot.last_seq = env.seq;
  if (auto problem = Implausible(robot, message)) {
    return Reject(session, *problem, env.seq);
  }
  robot.view.last_seen = received;
  robot.view.messages_accepted++;
  counters_.messages_accepted++;
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, robot_link::Odometry>) {
          HandleOdometry(robot, env, p);
        } else if constexpr (std::is_same_v<T, robot_link::LaserScanMessage>) {
          HandleScan(robot, p);
        } else if constexpr (std::is_same_v<T, robot_link::GasReading>) {
          HandleGas(robot, env, p, received);
        } else if constexpr (std::is_same_v<T, robot_link::GpsFix>) {
          HandleGpsFix(robot, env, p);
        } else if constexpr (std::is_same_v<T, robot_link::Heading>) {
          robot.view.heading_rad = p.yaw_rad;
          if (robot.fusion) robot.fusion->AddCompass(p.yaw_rad);
        } else if constexpr (std::is_same_v<T, robot_link::RobotStatus>) {
          robot.view.status = p;
          robot.dirty = true;
        } else if constexpr (std::is_same_v<T, robot_link::Imu>) {
          robot.view.imu = p;
        } else if constexpr (std::is_same_v<T, robot_link::Warning>) {
          HandleWarning(robot, env, p, received);
        } else if constexpr (std::is_same_v<T,
                                            robot_link::CommandStateReport>) {
          if (auto refused = commands_->Report(robot.view.id, p)) {
            Reject(session, *refused, env.seq);
          }
        } else if constexpr (std::is_same_v<T, robot_link::StereoFrame>) {
          robot.view.stereo_frames++;
          robot.view.bulk_bytes += p.left.size() + p.right.size();
          HandleStereoFrame(robot, env, p);
        } else if constexpr (std::is_same_v<T, robot_link::PointCloud>) {
          robot.view.point_clouds++;
          robot.view.bulk_bytes += p.values.size() * sizeof(float);
          HandlePointCloud(robot, env, p);
        }
      },
      message.payload);
}

std::optional<Error> Station::Implausible(
    const RobotState& robot, const robot_link::RobotMessage& message) const {
  const auto& env = message.envelope;
  if (const auto* odom = std::get_if<robot_link::Odometry>(&message.payload)) {
    if (robot.last_raw_odometry) {
      const auto& last = *robot.last_raw_odometry;
      const double dt_s =
          std::chrono::duration<double>(env.stamp - last.stamp).count();
      const double d_m = std::hypot(odom->x_m - last.x_m, odom->y_m - last.y_m);
      if (dt_s >= 0 && d_m > kMaxPlausibleSpeedMps * std::max(dt_s, 0.02)) {
        return Error{"implausible_motion", "odometry moved " +
                                               std::to_string(d_m) + " m in " +
                                               std::to_string(dt_s) + " s"};
      }
    }
  }
  if (const auto* gas = std::get_if<robot_link::GasReading>(&message.payload)) {
    if (!robot.view.gas.contains(gas->gas) &&
        robot.view.gas.size() >= kMaxGasesPerRobot) {
      return Error{"too_many_gases", "a robot may report at most 16 gases"};
    }
    // Channels counted whether or not their gas has alarm thresholds: each
    // one is state the station keeps (its calibration state, its flags).
    if ((!gas_alarms_->HasChannel(robot.view.id, gas->sensor_id, gas->gas) &&
         gas_alarms_->channels(robot.view.id) >= kMaxGasSensorsPerRobot) ||
        (!robot.sensor_flags.contains(gas->sensor_id) &&
         robot.sensor_flags.size() >= kMaxGasSensorsPerRobot)) {
      return Error{"too_many_sensors",
                   "a robot may report at most 32 gas sensor channels"};
    }
  }
  return std::nullopt;
}

void Station::HandleHello(const std::shared_ptr<WebSocketSession>& session,
                          const robot_link::RobotMessage& message,
                          Time received) {
  const auto& env = message.envelope;
  const auto& hello = std::get<robot_link::Hello>(message.payload);
  auto existing = robot_of_session_.find(session->id());
  if (existing != robot_of_session_.end() && existing->second != env.robot) {
    return Reject(session,
                  {"robot_mismatch", "this link already belongs to robot '" +
                                         existing->second + "'"},
                  env.seq);
  }
  // Authentication: the token's hash must match the provisioned one.
  auto record = store_.FindRobot(env.robot);
  std::string why;
  if (!record) {
    storage_health_.Failed(record.error().message);
    why = "the station cannot read its robot registry (" +
          record.error().message + ")";
  } else if (!record->has_value() || (*record)->token_sha256.empty()) {
    why = "robot is not provisioned (canary-station robots add " + env.robot +
          ")";
  } else if (!security::ConstantTimeEquals(security::Sha256Hex(hello.token),
                                           (*record)->token_sha256)) {
    why = "wrong token";
  } else if ((*record)->kind != KindName(hello.kind)) {
    why = "provisioned as " + (*record)->kind + ", hello says " +
          KindName(hello.kind);
  }
  if (!why.empty()) {
    counters_.auth_failures++;
    CANARY_LOG(Warning) << "robot link from " << session->remote()
                        << " refused: robot '" << env.robot << "': " << why;
    // The robot learns only that it failed, not which part was wrong.
    Reject(session,
           {"auth_failed", "unknown robot id, wrong token or wrong kind"},
           std::nullopt);
    session->Close(websocket::close_code::policy_error,
                   "authentication failed");
    awaiting_hello_.erase(session->id());
    return;
  }
  auto it = robots_.find(env.robot);
  if (it == robots_.end()) {
    if (robots_.size() >= kMaxRobots) {
      return Reject(session,
                    {"too_many_robots", "the station tracks at most 64 robots"},
                    env.seq);
    }
    it = robots_.emplace(env.robot, RobotState{}).first;
    it->second.view.id = env.robot;
  }
  RobotState& robot = it->second;
  if (robot.session_id != 0 && robot.session_id != session->id()) {
    // One live session per robot: the newer link wins (a robot that lost its
    // link reconnects before the old TCP connection times out).
    if (auto old = robot.session.lock()) {
      old->Close(websocket::close_code::policy_error,
                 "replaced by a newer connection");
    }
    robot_of_session_.erase(robot.session_id);
    CANARY_LOG(Info) << "robot " << env.robot
                     << ": new connection replaces session "
                     << robot.session_id;
  }
  robot.session_id = session->id();
  robot.session = session;
  {
    MutexLock lock(sessions_mutex_);
    unauthenticated_.erase(session->id());
  }
  session->Grant(robot_link::kMaxBinaryFrameBytes,
                 WebSocketLimits{}.max_messages_in_flight);
  if (hello.boot_id != robot.boot_id) {
    // A boot this station has not seen in this run: continue from what the
    // database remembers of it (a station restart), else from the start.
    const auto& stored = **record;
    robot.last_seq = stored.boot_id == hello.boot_id ? stored.last_seq : 0;
    robot.saved_seq = robot.last_seq;
    robot.track.Reset();
    robot.fusion.reset();
    robot.last_raw_odometry.reset();
    robot.clock = robot_link::ClockOffsetEstimator();  // Maybe a new clock.
    // Its odometry starts afresh, so does its filter: found in the map it
    // made (around its last pose), it continues that map; else it starts a
    // new frame, whose tiles replace the old ones where they meet.
    robot.fusion_start.reset();
    if (stored.boot_id == hello.boot_id) {
      // A boot this station corrected before it restarted: its corrections
      // place the readings it buffered meanwhile, and its fusion goes on
      // from the last one (its odometry went on; the map starts again, in
      // the site frame that correction leads to).
      auto loaded = store_.LoadOdometryCorrections(env.robot, hello.boot_id,
                                                   kCorrectionsLoaded);
      if (!loaded) {
        storage_health_.Failed(loaded.error().message);
        // Its past corrections are unknown: its own poses of that past
        // place nothing (§ 3.10 falls to the next rule).
        robot.track.MarkCorrectionsLost();
        CANARY_LOG(Warning) << "robot " << env.robot
                            << ": its odometry corrections could not be read ("
                            << loaded.error().message
                            << "); readings it buffered are placed without";
      } else if (!loaded->empty()) {
        std::vector<mapping::StampedCorrection> samples;
        samples.reserve(loaded->size());
        for (const auto& c : *loaded) {
          samples.push_back(
              {ToUnixSeconds(c.robot_time), {c.x_m, c.y_m, c.yaw_rad}});
        }
        robot.track.corrections().Assign(std::move(samples));
        robot.fusion_start =
            robot.track.corrections().samples().back().correction;
        CANARY_LOG(Info) << "robot " << env.robot << ": boot " << hello.boot_id
                         << " goes on from its last odometry correction ("
                         << loaded->size() << " on record)";
      }
    } else if (auto pruned =
                   store_.PruneOdometryCorrections(env.robot, hello.boot_id);
               !pruned) {
      // A new boot: the old ones' corrections place nothing any more.
      storage_health_.Failed(pruned.error().message);
    }
    if (slam_) slam_->Reset(env.robot);
    // The new filter's trajectory says nothing of the old boot's readings
    // (and a new clock could put them on it by mistake).
    robot.placed_gas.clear();
    site_frame_->ForgetRobot(env.robot);  // Poses of a frame now gone.
  }
  robot.boot_id = hello.boot_id;
  // A robot whose software restarted with saved state keeps its boot (and
  // sequence) but its odometry may start afresh: no speed check across it.
  robot.last_raw_odometry.reset();
  robot.acked_seq = alarms_->AckLimit(robot.view.id, robot.boot_id,
                                      robot.last_seq);  // The welcome tells it.
  robot.view.kind = hello.kind;
  robot.view.declared_sensors = hello.sensors;
  gas_sensors_.DeclareSensors(env.robot, hello.sensors);
  for (const auto& sensor : hello.sensors) {
    if (!robot_link::IsKnownSensorType(sensor.type)) {
      CANARY_LOG(Warning) << "robot " << env.robot << ": sensor '" << sensor.id
                          << "' is of type '" << sensor.type
                          << "', which this station does not support; its "
                             "data will be refused";
    }
  }
  robot.view.connected = true;
  robot.view.last_seen = received;
  robot.dirty = true;
  robot_of_session_[session->id()] = env.robot;
  awaiting_hello_.erase(session->id());
  counters_.messages_accepted++;
  storage::RobotRecord seen;
  seen.id = env.robot;
  seen.kind = KindName(hello.kind);
  seen.first_seen = seen.last_seen = received;
  if (auto s = store_.UpsertRobot(seen); !s) {
    storage_health_.Failed(s.error().message);
    CANARY_LOG(Error) << "storing robot " << env.robot
                      << " failed: " << s.error().message;
  }
  if (auto s = store_.SaveLastSeq(env.robot, robot.boot_id, robot.acked_seq);
      !s) {
    storage_health_.Failed(s.error().message);
  } else {
    robot.saved_seq = robot.acked_seq;
  }
  CANARY_LOG(Info) << "robot " << env.robot << " (" << KindName(hello.kind)
                   << ", " << hello.sensors.size() << " sensors"
                   << (hello.software.empty() ? "" : ", " + hello.software)
                   << ") authenticated from " << session->remote() << "; boot "
                   << hello.boot_id << " continues after seq "
                   << robot.last_seq;
  SendToRobot(session, robot_link::EncodeWelcome({CANARY_VERSION, env.robot,
                                                  robot.acked_seq, Now()}));
  robot.last_time_sync = std::chrono::steady_clock::now();
  SendToRobot(session, robot_link::EncodeTimeSync(ToUnixSeconds(Now())));
  commands_->Reconnected(robot.view.id);
}

void Station::HandleTimeReply(RobotState& robot,
                              const robot_link::TimeReply& reply,
                              Time received) {
  const double t4 = ToUnixSeconds(received);
  // Only answers to our own recent requests count.
  if (reply.t1_s > t4 || t4 - reply.t1_s > 30) return;
  const bool first = !robot.clock.has_estimate();
  robot.clock.AddExchange(reply.t1_s, reply.t2_s, reply.t3_s, t4);
  robot.view.clock_offset_s = robot.clock.OffsetAt(t4);
  robot.view.clock_rate = robot.clock.rate();
  robot.view.rtt_s = robot.clock.rtt_s();
  if (first && robot.view.clock_offset_s &&
      std::abs(*robot.view.clock_offset_s) > 1.0) {
    CANARY_LOG(Warning) << "robot " << robot.view.id << ": clock differs by "
                        << *robot.view.clock_offset_s
                        << " s from the station's; stamps are corrected";
  }
}

Time Station::StationTime(const RobotState& robot, Time robot_stamp) const {
  const auto station_s = robot.clock.ToStation(ToUnixSeconds(robot_stamp));
  if (!station_s || !std::isfinite(*station_s) || *station_s <= 0 ||
      *station_s > 4102444800.0) {
    return robot_stamp;
  }
  return FromUnixSeconds(*station_s);
}

void Station::SendTimeSyncs() {
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, r] : robots_) {
    if (r.session_id == 0 || now - r.last_time_sync < kTimeSyncPeriod) continue;
    if (auto s = r.session.lock()) {
      r.last_time_sync = now;
      SendToRobot(s, robot_link::EncodeTimeSync(ToUnixSeconds(Now())));
    }
  }
}

void Station::HandleOdometry(RobotState& robot, const robot_link::Envelope& env,
                             const robot_link::Odometry& odom) {
  robot.last_raw_odometry =
      RawOdometry{env.stamp, odom.x_m, odom.y_m, odom.yaw_rad};
  if (!robot.fusion) {
    robot.fusion.emplace(config_.pose_fusion);
    if (robot.fusion_start) robot.fusion->StartWith(*robot.fusion_start);
    robot.fusion_start.reset();
  }
  const mapping::Pose2D fused =
      robot.fusion->AddOdometry({odom.x_m, odom.y_m, odom.yaw_rad});
  const Pose3 odometry_pose{fused.x_m, fused.y_m, odom.z_m, fused.yaw_rad};
  const Pose3 pose = robot.track.Corrected(odometry_pose);
  robot.view.pose = pose;
  robot.dirty = true;
  site3d_->AddPose(robot.view.id, KindName(robot.view.kind), pose.x_m, pose.y_m,
                   pose.z_m, ToUnixSeconds(env.stamp));
  robot.track.AddOdometry(env.stamp, odometry_pose, robot.session_id);
  // The correction from the raw odometry to the site frame now (fusion and
  // SLAM), kept as it changes: it places the robot's own poses later.
  const mapping::Pose2D raw{odom.x_m, odom.y_m, odom.yaw_rad};
  const mapping::Pose2D correction = mapping::Compose(
      mapping::Pose2D{pose.x_m, pose.y_m, pose.yaw_rad}, mapping::Inverse(raw));
  if (robot.track.corrections().Record(ToUnixSeconds(env.stamp), correction)) {
    for (const auto& c : robot.track.corrections().TakeNew()) {
      readings_->AddCorrection({robot.view.id, robot.boot_id,
                                FromUnixSeconds(c.t_s), c.correction.x_m,
                                c.correction.y_m, c.correction.yaw_rad});
    }
  }
  if (robot.view.slam) return;  // The trajectory comes from the filter.
  const bool moved =
      robot.trajectory.empty() ||
      std::hypot(pose.x_m - robot.trajectory.back()[0],
                 pose.y_m - robot.trajectory.back()[1]) >= kTrajectoryStepM;
  if (moved) {
    robot.trajectory.push_back({pose.x_m, pose.y_m});
    robot.trail_pending.push_back({pose.x_m, pose.y_m});
    if (robot.trajectory.size() > kMaxTrajectoryPoints) {
      robot.trajectory = Decimate(robot.trajectory, kMaxTrajectoryPoints / 2);
    }
  }
}

void Station::HandlePointCloud(RobotState& robot,
                               const robot_link::Envelope& env,
                               const robot_link::PointCloud& cloud) {
  // The sensor at the robot's base, level: the base pose at the cloud's
  // stamp (SLAM-corrected for a ground robot, odometry with height for a
  // UAV) moves the points into the site frame.
  const std::optional<Pose3> pose = PoseAt(robot, env.stamp);
  if (!pose) {
    counters_.clouds_without_pose++;
    return;
  }
  const double c = std::cos(pose->yaw_rad), s = std::sin(pose->yaw_rad);
  const size_t stride = cloud.has_intensity ? 4 : 3;
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.points());
  for (size_t i = 0; i + 2 < cloud.values.size(); i += stride) {
    const double x = cloud.values[i], y = cloud.values[i + 1],
                 z = cloud.values[i + 2];
    if (!std::isfinite(x)) continue;  // An organized cloud's hole.
    if (cloud.in_site_frame) {
      points.emplace_back(static_cast<float>(x), static_cast<float>(y),
                          static_cast<float>(z));
    } else {
      points.emplace_back(static_cast<float>(pose->x_m + c * x - s * y),
                          static_cast<float>(pose->y_m + s * x + c * y),
                          static_cast<float>(pose->z_m + z));
    }
  }
  site3d_->SubmitCloud(robot.view.id,
                       Eigen::Vector3d(pose->x_m, pose->y_m, pose->z_m),
                       std::move(points));
}

void Station::HandleStereoFrame(RobotState& robot,
                                const robot_link::Envelope& env,
                                const robot_link::StereoFrame& frame) {
  const std::optional<mapping::StereoRig> rig =
      mapping::KnownStereoRig(frame.calibration);
  if (!rig) {
    if (counters_.stereo_unknown_calibration++ == 0) {
      CANARY_LOG(Warning) << "robot " << robot.view.id
                          << ": stereo frames of unknown calibration '"
                          << frame.calibration << "' are not mapped";
    }
    return;
  }
  const std::optional<Pose3> pose = PoseAt(robot, env.stamp);
  if (!pose) {
    counters_.stereo_frames_without_pose++;
    return;
  }
  EncodedStereoFrame e;
  e.robot = robot.view.id;
  e.encoding = frame.encoding == robot_link::ImageEncoding::kMono8 ? "mono8"
               : frame.encoding == robot_link::ImageEncoding::kPng ? "png"
                                                                   : "jpeg";
  e.width = frame.width;
  e.height = frame.height;
  e.left = frame.left;
  e.right = frame.right;
  e.rig = *rig;
  e.site_T_base.linear() =
      Eigen::AngleAxisd(pose->yaw_rad, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  e.site_T_base.translation() =
      Eigen::Vector3d(pose->x_m, pose->y_m, pose->z_m);
  e.t_s = ToUnixSeconds(env.stamp);
  vision_->Submit(std::move(e));
}

void Station::SaveFeatureMap(bool force) {
  // The worker writes the text form every minute or so; only the last save
  // at shutdown serialises here.
  const std::optional<std::string> text =
      force ? vision_->TakeChangedMap() : vision_->TakeSnapshot();
  if (!text) return;
  if (auto st = store_.SaveFeatureMap(
          *text, static_cast<int64_t>(vision_->landmark_count()), Now());
      !st) {
    vision_->MarkMapUnsaved();  // Saved again at the next chance.
    storage_health_.Failed(st.error().message);
  }
}

std::optional<Pose3> Station::PoseAt(const RobotState& robot,
                                     Time stamp) const {
  const auto odometry = OdometryPoseAt(robot, stamp);
  if (!odometry || !robot.track.has_odometry()) return odometry;
  return robot.track.Corrected(*odometry);
}

std::optional<Pose3> Station::OdometryPoseAt(const RobotState& robot,
                                             Time stamp) const {
  if (!robot.track.has_odometry()) return robot.view.pose;
  bool before_history = false;
  auto pose = robot.track.OdometryPoseAt(stamp, &before_history);
  if (before_history) counters_.stamps_before_history++;
  return pose;
}

Placement Station::PlaceReading(
    const RobotState& robot, Time stamp,
    const std::optional<robot_link::ReportedPose>& reported) const {
  const bool slam_tracks =
      slam_ && robot.view.kind == robot_link::RobotKind::kUgv;
  return robot.track.Place(stamp, reported, robot.session_id, slam_tracks,
                           site_frame_->frame());
}

void Station::HandleScan(RobotState& robot,
                         const robot_link::LaserScanMessage& msg) {
  if (shed_this_scan_) {
    counters_.scans_shed++;
    return;
  }
  // Ground robots map through SLAM; a flying robot's 2D scans go in at its
  // odometry pose (no 2D SLAM for 3D motion).
  if (slam_ && robot.view.kind == robot_link::RobotKind::kUgv) {
    if (!robot.track.has_odometry()) {
      counters_.scans_without_pose++;  // The filter needs odometry.
      return;
    }
    // The filter wants raw motion: odometry, uncorrected.
    const auto odometry = OdometryPoseAt(robot, msg.scan.stamp);
    if (!odometry) {
      counters_.scans_without_pose++;  // Stamped before the history.
      return;
    }
    slam_->Submit(robot.view.id, msg.scan,
                  {odometry->x_m, odometry->y_m, odometry->yaw_rad},
                  ToUnixSeconds(msg.scan.stamp));
    counters_.scans_inserted++;
    return;
  }
  const auto pose = PoseAt(robot, msg.scan.stamp);
  if (!pose) {
    counters_.scans_without_pose++;  // Nothing to place it with yet.
    return;
  }
  const mapping::Pose2D at{pose->x_m, pose->y_m, pose->yaw_rad};
  if (!slam_) {
    counters_.grid_cells_dropped +=
        static_cast<uint64_t>(grid_.InsertScan(at, msg.scan));
  } else {
    counters_.grid_cells_dropped +=
        static_cast<uint64_t>(odometry_map_.InsertScan(at, msg.scan));
    ComposeSiteTiles(odometry_map_.TakeDirtyTiles());
  }
  counters_.scans_inserted++;
}

void Station::ComposeSiteTiles(const std::vector<mapping::TileIndex>& tiles) {
  std::vector<const mapping::OccupancyGrid*> maps = {&odometry_map_};
  for (const auto& [id, r] : robots_)
    if (r.slam_map) maps.push_back(&*r.slam_map);
  const auto tile_cells = static_cast<uint64_t>(config_.grid.tile_cells);
  for (const auto& tile : tiles) {
    if (!grid_.SetTileToSum(tile, maps))
      counters_.grid_cells_dropped += tile_cells * tile_cells;
  }
}

void Station::ApplySlamUpdate(SlamUpdate update) {
  auto it = robots_.find(update.robot);
  if (it == robots_.end()) return;
  RobotState& robot = it->second;
  robot.track.set_map_from_odometry(update.map_from_odometry);
  if (robot.track.has_odometry())
    robot.view.pose = robot.track.Corrected(robot.track.latest_odometry());
  const mapping::Pose2D odometry = mapping::Compose(
      mapping::Inverse(update.map_from_odometry), update.pose_in_map);
  robot.view.slam = RobotView::Slam{
      update.particles,
      update.stats.processed,
      update.stats.resamplings,
      update.stats.last_neff,
      std::hypot(update.pose_in_map.x_m - odometry.x_m,
                 update.pose_in_map.y_m - odometry.y_m),
      mapping::NormalizeAngle(update.pose_in_map.yaw_rad - odometry.yaw_rad)};
  robot.dirty = true;

  // The trail: extended while the past stays put; redrawn when the filter
  // moved it (a loop closed, another particle became the best).
  const auto& before = robot.slam_trajectory;
  const auto& after = update.trajectory;
  bool redraw = robot.slam_trajectory.empty() || after.size() < before.size();
  // The robot time from which the past changed (the node before the first
  // that moved): readings before it stay where they are.
  double redraw_from_t_s = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; !redraw && i < before.size(); ++i) {
    redraw = std::hypot(after[i].pose.x_m - before[i].pose.x_m,
                        after[i].pose.y_m - before[i].pose.y_m) > kTrailRedrawM;
    if (redraw && i > 0) redraw_from_t_s = after[i - 1].t_s;
  }
  if (redraw) {
    robot.trajectory.clear();
    for (const auto& p : after)
      robot.trajectory.push_back({p.pose.x_m, p.pose.y_m});
    robot.trail_pending = Decimate(robot.trajectory, kSnapshotTrajectoryPoints);
    robot.trail_reset = true;
  } else {
    for (std::size_t i = before.size(); i < after.size(); ++i) {
      robot.trajectory.push_back({after[i].pose.x_m, after[i].pose.y_m});
      robot.trail_pending.push_back(robot.trajectory.back());
    }
  }
  if (robot.trajectory.size() > kMaxTrajectoryPoints)
    robot.trajectory = Decimate(robot.trajectory, kMaxTrajectoryPoints / 2);
  robot.slam_trajectory = std::move(update.trajectory);
  if (redraw) ReplaceAlongTrajectory(robot, redraw_from_t_s);

  if (!update.map_patch) return;
  if (!robot.slam_map) robot.slam_map.emplace(config_.grid);
  std::vector<mapping::TileIndex> touched = update.map_patch->AllTiles();
  touched.insert(touched.end(), update.map_removed.begin(),
                 update.map_removed.end());
  robot.slam_map->ApplyPatch(std::move(*update.map_patch), update.map_removed);
  robot.slam_map->TakeDirtyTiles();  // Only the site map's are sent.
  ComposeSiteTiles(touched);
}

void Station::ReplaceAlongTrajectory(RobotState& robot, double from_t_s) {
  const auto& trajectory = robot.slam_trajectory;
  if (trajectory.size() < 2) return;
  // Readings arrive in nearly the order they were taken (resends after an
  // outage come late): start a minute before the change.
  constexpr double kArrivalDisorderS = 60;
  auto first =
      std::lower_bound(robot.placed_gas.begin(), robot.placed_gas.end(),
                       from_t_s - kArrivalDisorderS,
                       [](const RobotState::PlacedGasReading& p, double t) {
                         return p.t_s < t;
                       });
  // A reading placed by the robot's own pose moves only where the
  // trajectory has nodes close around it: across a gap in the scans (a
  // link cut) its own pose is better than a line between two nodes.
  constexpr double kStrictMaxGapS = 1.0;
  for (auto it = first; it != robot.placed_gas.end(); ++it) {
    const auto& placed = *it;
    const auto pose = PoseOnTrajectory(
        trajectory, placed.t_s,
        placed.strict ? kStrictMaxGapS
                      : std::numeric_limits<double>::infinity());
    if (!pose) continue;
    auto moved =
        gas_maps_.Move(placed.ref, pose->x_m, pose->y_m, kGasReadingMoveM);
    if (moved && *moved) counters_.gas_readings_moved++;
  }
  alarms_->ForEachInMemory([&](storage::AlarmRecord& a) {
    // An alarm of unknown position stays unknown: its reading could not
    // be placed, and the trajectory across that moment is a guess.
    if (a.robot != robot.view.id || a.source != "station" || a.id <= 0 ||
        a.boot_id != robot.boot_id || !a.position_known) {
      return;
    }
    const double t_s = ToUnixSeconds(a.robot_time);
    const auto pose = PoseOnTrajectory(trajectory, t_s);
    if (!pose || std::hypot(pose->x_m - a.x_m, pose->y_m - a.y_m) < kAlarmMoveM)
      return;
    a.x_m = pose->x_m;
    a.y_m = pose->y_m;
    // The peak's moment on the robot's clock.
    const double peak_t_s =
        t_s + std::chrono::duration<double>(a.peak_time - a.time).count();
    if (const auto peak = PoseOnTrajectory(trajectory, peak_t_s);
        peak && a.peak_position_known) {
      a.peak_x_m = peak->x_m;
      a.peak_y_m = peak->y_m;
    }
    PlaceInWgs84(site_frame_->frame(), a);
    if (auto s = store_.UpdateAlarmPosition(a); !s) {
      storage_health_.Failed(s.error().message);
      return;
    }
    counters_.alarms_moved++;
    Json j = AlarmJson(a);
    j["stored"] = true;
    Broadcast(Dump({{"type", "alarm_update"}, {"alarm", j}}), false);
  });
}

void Station::HandleGpsFix(RobotState& robot, const robot_link::Envelope& env,
                           const robot_link::GpsFix& fix) {
  robot.view.gps = fix;
  // The latest fix itself, kept past later no-fix messages: a reading of
  // its moment is placed by it.
  if (fix.status != robot_link::GpsStatus::kNoFix) {
    robot.track.AddFix(env.stamp, fix, robot.session_id);
  }
  robot.dirty = true;
  if (!config_.site_fit.enabled || fix.status == robot_link::GpsStatus::kNoFix)
    return;
  if (auto pose = PoseAt(robot, env.stamp)) {
    site_frame_->AddFix(robot.view.id, *pose, fix, ToUnixSeconds(env.stamp));
  }
}

Json Station::SiteFrameJson() const {
  const auto view = site_frame_->view();
  Json j = SiteJson(view.site);
  j["source"] = view.source;
  if (view.fit) {
    const auto& f = *view.fit;
    j["fit"] = {{"correspondences", f.correspondences},
                {"rms_residual_m", std::round(f.rms_residual_m * 100) / 100},
                {"x_axis_sigma_deg",
                 std::round(f.yaw_sigma_rad * 180 / M_PI * 1000) / 1000},
                {"origin_sigma_m", std::round(f.origin_sigma_m * 100) / 100},
                {"fitted", FormatIso8601(view.applied_at)}};
  }
  return j;
}

void Station::AddToGasMaps(RobotState& robot, const std::string& gas,
                           const std::string& unit, double value, double t_s,
                           const Pose3& where, const std::string& flags,
                           const Placement& placed, double robot_t_s) {
  if (auto st = site3d_->AddGas(robot.view.id, gas, unit, where.x_m, where.y_m,
                                where.z_m, value, t_s);
      !st) {
    CANARY_LOG(Debug) << "3D gas map refused a reading of robot "
                      << robot.view.id << ": " << st.error().message;
  }
  // The 2D map is of the air at ground level; a UAV's readings at height
  // go to the 3D map only.
  if (where.z_m > kGroundGasMaxHeightM) {
    counters_.gas_readings_at_height++;
    return;
  }
  auto added = gas_maps_.Add(gas, unit, where.x_m, where.y_m, value, t_s,
                             !mapping::FlagsTrusted(flags));
  if (!added) {
    counters_.gas_map_rejected++;
    CANARY_LOG(Debug) << "gas map refused a reading of robot " << robot.view.id
                      << ": " << added.error().message;
    return;
  }
  counters_.gas_map_readings++;
  if (!placed.tracked) return;
  // In time order (a late reading goes where it belongs), so a SLAM
  // correction of the past finds it.
  RobotState::PlacedGasReading p{*added, robot_t_s, placed.strict};
  auto at =
      std::upper_bound(robot.placed_gas.begin(), robot.placed_gas.end(), p.t_s,
                       [](double t, const RobotState::PlacedGasReading& q) {
                         return t < q.t_s;
                       });
  robot.placed_gas.insert(at, p);
  if (robot.placed_gas.size() > kMaxPlacedGas)
    robot.placed_gas.erase(robot.placed_gas.begin());
}

void Station::HandleGas(RobotState& robot, const robot_link::Envelope& env,
                        const robot_link::GasReading& sent, Time received) {
  // The station's calibration of a raw signal (else the robot's value),
  // cross-sensitivity corrected, and the sensor's flags: from here on the
  // reading is what the station made of it.
  const Time station_time = StationTime(robot, env.stamp);
  auto converted =
      gas_sensors_.Accept(robot.view.id, sent, ToUnixSeconds(station_time));
  if (!converted) {
    if (auto s = robot.session.lock()) Reject(s, converted.error(), env.seq);
    return;
  }
  robot_link::GasReading reading = sent;
  reading.value = converted->value;
  reading.unit = converted->unit;
  reading.has_value = true;
  robot.sensor_flags[reading.sensor_id] = {converted->flags,
                                           converted->calibration_id};
  if (!mapping::IsTrusted(converted->flags)) counters_.flagged_readings++;
  const std::string flags = mapping::FormatSensorFlags(converted->flags);
  robot.view.gas[reading.gas] =
      GasLatest{reading.value, reading.unit, env.stamp, flags};
  robot.dirty = true;
  // Where was it taken (docs/robot-link.md § 3.10): by the robot's own
  // odometry pose, else the station's odometry history where that is
  // honest, else a GPS fix of the moment, else nowhere. An unplaced reading
  // keeps its value (it alarms), never a made-up position.
  const Placement placed = PlaceReading(robot, env.stamp, sent.odometry_pose);
  const std::optional<Pose3>& where = placed.where;
  if (placed.how == "robot_pose") {
    counters_.gas_placed_by_robot_pose++;
  } else if (placed.how == "odometry") {
    counters_.gas_placed_by_odometry++;
  } else if (placed.how == "gps") {
    counters_.gas_placed_by_gps++;
  } else {
    counters_.gas_readings_unplaced++;
    if (!robot.warned_no_pose) {
      robot.warned_no_pose = true;
      CANARY_LOG(Warning)
          << "robot " << robot.view.id
          << ": a gas reading could not be placed (no odometry_pose, no "
             "odometry or GPS fix at its stamp): stored with its position "
             "unknown (counted in gas_readings_unplaced)";
    }
  }
  auto rounded = [](double v) { return std::round(v * 1000) / 1000; };
  Json frame = {{"type", "gas"},
                {"robot", robot.view.id},
                {"gas", reading.gas},
                {"value", reading.value},
                {"unit", reading.unit},
                {"stamp", FormatIso8601(env.stamp)},
                {"seq", env.seq},
                {"x_m", where ? Json(rounded(where->x_m)) : Json(nullptr)},
                {"y_m", where ? Json(rounded(where->y_m)) : Json(nullptr)},
                {"z_m", where ? Json(rounded(where->z_m)) : Json(nullptr)},
                {"placement", placed.how},
                {"sensor_id", reading.sensor_id},
                {"calibration_id", converted->calibration_id},
                {"sensor_flags", flags}};
  Broadcast(Dump(frame), false);

  // Kept with its raw signal and calibration, so history can be
  // recomputed when the sensor is recalibrated.
  {
    storage::GasReadingRecord r;
    r.robot = robot.view.id;
    r.boot_id = robot.boot_id;
    r.seq = env.seq;
    r.sensor_id = reading.sensor_id;
    r.gas = reading.gas;
    r.time = station_time;
    r.received = received;
    r.position_known = where.has_value();
    if (where) {
      r.x_m = where->x_m;
      r.y_m = where->y_m;
      r.z_m = where->z_m;
    }
    r.placement = placed.how;
    r.value = reading.value;
    r.unit = reading.unit;
    if (sent.raw) {
      r.raw_value = sent.raw->value;
      r.raw_unit = sent.raw->unit;
      r.temperature_c = sent.raw->temperature_c;
      r.humidity_pct = sent.raw->humidity_pct;
      r.uptime_s = sent.raw->uptime_s;
    }
    r.cross_correction = converted->apparent - converted->value;
    r.calibration_id = converted->calibration_id;
    r.flags = flags;
    // A database that cannot keep up must not grow the station without
    // bound: the oldest waiting go (counted; they are still in the maps).
    readings_->AddReading(std::move(r));
  }

  // In the thresholds' unit, once, where the station has thresholds for
  // this gas (robots may report one gas in different units): the maps and
  // the alarm rules both take it so.
  const mapping::GasThresholds* thresholds =
      gas_alarms_->ThresholdsFor(reading.gas);
  const std::optional<double> in_thresholds_unit =
      gas_alarms_->InThresholdsUnit(reading.gas, reading.value, reading.unit);
  // A reading of unknown position (counted in gas_readings_unplaced) stays
  // out of the maps: put anywhere, it would draw a plume that is not there.
  if (where) {
    AddToGasMaps(robot, reading.gas,
                 in_thresholds_unit ? thresholds->unit : reading.unit,
                 in_thresholds_unit.value_or(reading.value),
                 ToUnixSeconds(station_time), *where, flags, placed,
                 ToUnixSeconds(env.stamp));
  }
  JudgedReading judged;
  judged.robot = robot.view.id;
  judged.boot_id = robot.boot_id;
  judged.seq = env.seq;
  judged.time = station_time;
  judged.robot_time = env.stamp;
  judged.received = received;
  judged.sensor_id = reading.sensor_id;
  judged.gas = reading.gas;
  judged.value = reading.value;
  judged.unit = reading.unit;
  judged.in_thresholds_unit = in_thresholds_unit;
  judged.where = where;
  judged.placed_by_gps = placed.how == "gps";
  judged.sensor_flags = converted->flags;
  judged.calibration_id = converted->calibration_id;
  if (auto refused = gas_alarms_->Judge(judged, site_frame_->frame())) {
    if (auto s = robot.session.lock()) Reject(s, *refused, env.seq);
  }
}

storage::AlarmRecord Station::NewAlarm(const RobotState& robot,
                                       const robot_link::Envelope& env,
                                       Time received,
                                       const std::string& sensor_id,
                                       const std::string& gas) const {
  storage::AlarmRecord a;
  a.time = StationTime(robot, env.stamp);
  a.robot_time = env.stamp;
  a.received = received;
  a.robot = robot.view.id;
  a.sensor_id = sensor_id;
  a.seq = env.seq;
  a.boot_id = robot.boot_id;
  a.gas = gas;
  return a;
}

void Station::HandleWarning(RobotState& robot, const robot_link::Envelope& env,
                            const robot_link::Warning& w, Time received) {
  storage::AlarmRecord a = NewAlarm(robot, env, received, w.sensor_id, w.gas);
  a.source = "robot";
  a.sensor_flags = mapping::FormatSensorFlags(
      gas_sensors_.Flags(robot.view.id, w.sensor_id, ToUnixSeconds(received)));
  a.value = w.value;
  a.unit = w.unit;
  a.level = w.level;
  a.threshold = w.threshold;
  // Where the robot was: its own odometry pose through the station's
  // correction at the stamp (docs/robot-link.md § 3.10), else the position
  // the papers' warning carries, as the robot sent it.
  if (w.odometry_pose &&
      robot.track.CorrectionKnown(ToUnixSeconds(env.stamp))) {
    const Pose3 p = robot.track.CorrectReportedPose(ToUnixSeconds(env.stamp),
                                                    *w.odometry_pose);
    a.x_m = p.x_m;
    a.y_m = p.y_m;
    a.z_m = p.z_m;
    counters_.warnings_placed_by_robot_pose++;
  } else {
    a.x_m = w.x_m;
    a.y_m = w.y_m;
    a.z_m = w.z_m;
  }
  const auto geo = site_frame_->frame().ToGeodetic(a.x_m, a.y_m, a.z_m);
  a.lat_deg = w.lat_deg.value_or(geo.lat_deg);
  a.lon_deg = w.lon_deg.value_or(geo.lon_deg);
  a.alt_m = geo.alt_m;
  if (w.lat_deg && w.lon_deg) a.georef = "robot_gps";
  a.mgrs = geo::ToMgrs(a.lat_deg, a.lon_deg).value_or("");
  // Counted once: a warning resent after a station restart is a duplicate.
  // It lives by its sensor's readings (GasAlarms::WatchWarning); a robot that
  // sends none leaves it to the operator's acknowledgement.
  a.peak_value = a.value;
  a.peak_x_m = a.x_m;
  a.peak_y_m = a.y_m;
  a.peak_z_m = a.z_m;
  a.peak_time = a.time;
  if (auto id = alarms_->Commit(a)) {
    robot.view.warnings++;
    if (*id > 0) {
      a.id = *id;
      alarms_->StoreRaisedStep(a);
      gas_alarms_->WatchWarning(robot.view.id, a.id, w.sensor_id, w.gas, w.unit,
                                w.level, w.threshold, w.value);
    }
  }
}

// ---------------------------------------------------------------- commands

HttpResponse Station::PostCommand(const HttpRequest& request,
                                  const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& robot_id = call.params.at(0);
  auto it = robots_.find(robot_id);
  if (!robot_link::IsValidRobotId(robot_id) || it == robots_.end()) {
    return ErrorResponse(http::status::not_found, "unknown_robot",
                         "no robot '" + robot_id + "' has connected", v, ka);
  }
  const Json body = Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("command") ||
      !body["command"].is_string()) {
    return ErrorResponse(http::status::bad_request, "bad_command",
                         "body must be {\"command\": NAME, \"args\": {...}}", v,
                         ka);
  }
  const std::string name = body["command"].get<std::string>();
  const Json args = body.contains("args") && !body["args"].is_null()
                        ? body["args"]
                        : Json::object();
  auto decoded = robot_link::DecodeCommandArgs(name, Dump(args));
  if (!decoded) {
    return ErrorResponse(http::status::bad_request, decoded.error().code,
                         decoded.error().message, v, ka);
  }
  RobotState& robot = it->second;
  if (robot.session_id == 0 || robot.session.expired()) {
    return ErrorResponse(
        http::status::conflict, "robot_not_connected",
        "robot '" + robot_id + "' is not connected; the command was not sent",
        v, ka);
  }
  auto c = IssueCommand(robot, *decoded, call.actor());
  if (!c) {
    return ErrorResponse(http::status::service_unavailable, c.error().code,
                         c.error().message, v, ka);
  }
  // The operator's own motion command ends the station's mission.
  if (c->command != "set_thresholds") {
    auto m = missions_.find(robot_id);
    if (m != missions_.end() && IsUnderWay(m->second.state)) {
      EndMission(m->second, MissionState::kStopped,
                 "the operator sent " + c->command + " (#" +
                     std::to_string(c->id) + ")");
    }
  }
  return JsonResponse(http::status::accepted,
                      Dump({{"command", CommandJson(*c)}}), v, ka);
}

// ---------------------------------------------------------------- live feed

void Station::Broadcast(const std::string& frame, bool must_deliver) {
  if (live_.empty()) return;
  auto shared = std::make_shared<const std::string>(frame);
  for (auto it = live_.begin(); it != live_.end();) {
    if (auto s = it->second.lock()) {
      s->Send(shared, must_deliver);
      ++it;
    } else {
      it = live_.erase(it);
    }
  }
}

void Station::SendLiveSnapshot(
    const std::shared_ptr<WebSocketSession>& session) {
  auto send = [&](std::string frame) {
    session->Send(std::make_shared<const std::string>(std::move(frame)), true);
  };
  Json thresholds = Json::array();
  for (const auto& t : config_.thresholds) {
    thresholds.push_back({{"gas", t.gas},
                          {"unit", t.unit},
                          {"direction", t.oxygen ? "o2" : "rising"},
                          {"a1", t.a1},
                          {"a2", t.a2},
                          {"idlh", t.idlh ? Json(*t.idlh) : Json(nullptr)}});
  }
  send(Dump({{"type", "hello"},
             {"version", CANARY_VERSION},
             {"grid",
              {{"resolution_m", config_.grid.resolution_m},
               {"tile_cells", config_.grid.tile_cells}}},
             {"site", SiteFrameJson()},
             {"thresholds", thresholds},
             {"server_time", FormatIso8601(Now())}}));
  Json robots = Json::array();
  Json trajectories = Json::object();
  for (const auto& [id, r] : robots_) {
    robots.push_back(RobotViewJson(r));
    trajectories[id] =
        PointsJson(Decimate(r.trajectory, kSnapshotTrajectoryPoints));
  }
  Json alarms = Json::array();
  for (const auto& a : alarms_->recent()) {
    Json j = AlarmJson(a);
    j["stored"] = a.id != 0;  // Refused by the database: shown, flagged.
    if (a.id == 0) j["id"] = nullptr;
    alarms.push_back(std::move(j));
  }
  Json commands = Json::array();
  if (auto list = store_.ListCommands("", kSnapshotCommands)) {
    for (const auto& c : *list) commands.push_back(CommandJson(c));
  } else {
    storage_health_.Failed(list.error().message);
  }
  Json missions = Json::array();
  for (const auto& [id, m] : missions_) missions.push_back(MissionJson(m));
  send(Dump({{"type", "snapshot"},
             {"robots", std::move(robots)},
             {"missions", std::move(missions)},
             {"planning_version",
              planning_map_ ? Json(planning_map_->version) : Json(nullptr)},
             {"alarms", std::move(alarms)},
             {"commands", std::move(commands)},
             {"trajectories", std::move(trajectories)}}));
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
    const uint64_t ackable =
        alarms_->AckLimit(r.view.id, r.boot_id, r.last_seq);
    if (r.session_id != 0 && ackable > r.acked_seq &&
        now - r.last_ack_sent >= kMinAckInterval) {
      if (auto s = r.session.lock()) {
        // Persisted first: what is acknowledged is never taken again after a
        // station restart. If that fails, no ack this time (retried).
        bool saved = ackable <= r.saved_seq;
        if (!saved) {
          if (auto st = store_.SaveLastSeq(id, r.boot_id, ackable); !st) {
            // Every tick while the disk fails: logged once, when it starts.
            storage_health_.Failed("saving robot " + id +
                                   "'s sequence: " + st.error().message);
          } else {
            storage_health_.Worked();
            r.saved_seq = ackable;
            saved = true;
          }
        }
        if (saved) {
          SendToRobot(s, robot_link::EncodeAck(ackable));
          r.acked_seq = ackable;
          r.last_ack_sent = now;
        }
      }
    }
    if (!r.dirty) continue;
    r.dirty = false;
    Json frame = {{"type", "robot"},
                  {"robot", RobotViewJson(r)},
                  {"trail", PointsJson(r.trail_pending)}};
    if (r.trail_reset) frame["trail_reset"] = true;
    r.trail_pending.clear();
    r.trail_reset = false;
    Broadcast(Dump(frame), false);
  }
}

void Station::FlushTiles() {
  const auto dirty = grid_.TakeDirtyTiles();
  if (!dirty.empty()) ++site_map_version_;
  for (auto& f : TileFrames(grid_, dirty, kTilesPerFrame)) Broadcast(f, false);
  SubmitPlanningMap();
}

void Station::CloseSilentLinks() {
  const auto now = std::chrono::steady_clock::now();
  for (auto it = awaiting_hello_.begin(); it != awaiting_hello_.end();) {
    if (now - it->second.opened < kHelloTimeout) {
      ++it;
      continue;
    }
    if (auto s = it->second.session.lock()) {
      CANARY_LOG(Warning) << "closing robot link from " << s->remote()
                          << ": no hello within "
                          << std::chrono::duration_cast<std::chrono::seconds>(
                                 kHelloTimeout)
                                 .count()
                          << " s";
      s->Close(websocket::close_code::policy_error, "hello required");
    }
    it = awaiting_hello_.erase(it);
  }
}

void Station::ResyncLaggingDashboards() {
  // A dashboard that lost frames (slow link) has holes in its map and
  // trails; send it the whole state again, which it takes as a reset.
  for (const auto& [id, weak] : live_) {
    auto s = weak.lock();
    if (s && s->TakeResyncNeeded()) {
      CANARY_LOG(Info) << "dashboard " << s->remote()
                       << " fell behind: sending the full state again";
      SendLiveSnapshot(s);
    }
  }
}

void Station::BroadcastStats() {
  uint64_t dropped = 0;
  for (const auto& [id, weak] : live_) {
    if (auto s = weak.lock()) dropped += s->dropped_frames();
  }
  counters_.live_frames_dropped = dropped;
  Json frame = HealthJson();
  frame["type"] = "stats";
  frame["server_time"] = FormatIso8601(Now());
  Broadcast(Dump(frame), false);
}

// ---------------------------------------------------------------- HTTP API

Json Station::HealthJson() const {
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
      {"api_bad_parameters", counters_.api_bad_parameters.load()},
      {"alarm_exports", counters_.alarm_exports.load()},
      {"gas_map_readings", counters_.gas_map_readings.load()},
      {"gas_map_rejected", counters_.gas_map_rejected.load()},
      {"alarm_exports_failed", counters_.alarm_exports_failed.load()},
      {"readings_exports", counters_.readings_exports.load()},
      {"readings_exports_failed", counters_.readings_exports_failed.load()},
      {"gps_fixes_paired", site_frame_->counters().fixes_paired},
      {"site_frame_changes", site_frame_->counters().changes},
      {"alarms_regeoreferenced",
       site_frame_->counters().alarms_regeoreferenced},
      {"gas_readings_moved", counters_.gas_readings_moved.load()},
      {"alarms_moved", counters_.alarms_moved.load()},
      {"site3d", site3d_->HealthJson()},
      {"vision", vision_->HealthJson()},
      {"stereo_frames_without_pose",
       counters_.stereo_frames_without_pose.load()},
      {"stereo_unknown_calibration",
       counters_.stereo_unknown_calibration.load()},
      {"clouds_without_pose", counters_.clouds_without_pose.load()},
      {"stamps_before_history", counters_.stamps_before_history.load()},
      {"gas_readings_at_height", counters_.gas_readings_at_height.load()},
      {"gas_readings_stored", readings_->counters().readings_stored},
      {"gas_reading_batches_failed",
       readings_->counters().reading_batches_failed},
      {"gas_readings_flagged", counters_.flagged_readings.load()},
      {"gas_readings_unplaced", counters_.gas_readings_unplaced.load()},
      {"gas_readings_placed",
       {{"robot_pose", counters_.gas_placed_by_robot_pose.load()},
        {"odometry", counters_.gas_placed_by_odometry.load()},
        {"gps", counters_.gas_placed_by_gps.load()},
        {"unknown", counters_.gas_readings_unplaced.load()}}},
      {"warnings_placed_by_robot_pose",
       counters_.warnings_placed_by_robot_pose.load()},
      {"odometry_corrections_stored", readings_->counters().corrections_stored},
      {"odometry_corrections_dropped",
       readings_->counters().corrections_dropped},
      {"odometry_correction_batches_failed",
       readings_->counters().correction_batches_failed},
      {"sensor_record_reloads", counters_.sensor_record_reloads.load()},
      {"gas_readings_dropped", readings_->counters().readings_dropped},
      {"cross_sensitivity_failures", gas_sensors_.cross_failures()},
      {"missions",
       {{"plans_made", counters_.plans_made.load()},
        {"plans_failed", counters_.plans_failed.load()},
        {"paths_sent", counters_.mission_paths_sent.load()},
        {"replans", counters_.mission_replans.load()},
        {"done", counters_.missions_done.load()},
        {"failed", counters_.missions_failed.load()},
        {"planner", config_.missions.planner},
        {"maps_built", planning_->counters().maps_built.load()},
        {"maps_cancelled", planning_->counters().maps_cancelled.load()},
        {"map_build_failures", planning_->counters().map_build_failures.load()},
        {"last_build_s", planning_->counters().last_build_s.load()},
        {"jobs_refused", planning_->counters().jobs_refused.load()}}},
      {"site_frame",
       [&] {
         const auto view = site_frame_->view();
         Json j = SiteFrameJson();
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

namespace {

// Files the login page needs before anybody has logged in.
bool IsPublicFile(std::string_view path) {
  return path == "/login.html" || path == "/login.js" || path == "/style.css" ||
         path == "/theme.js" || path == "/favicon.ico";
}

std::string_view PathOf(std::string_view target) {
  return target.substr(0, target.find('?'));
}

// For the audit log: what a refused request tried.
std::string RequestLine(const HttpRequest& request) {
  return std::string(request.method_string()) + " " +
         std::string(PathOf(Sv(request.target()))).substr(0, 200);
}

bool IsAccountRoute(RouteId id) {
  switch (id) {
    case RouteId::kLogin:
    case RouteId::kLogout:
    case RouteId::kSession:
    case RouteId::kChangeOwnPassword:
    case RouteId::kUsers:
    case RouteId::kCreateUser:
    case RouteId::kChangeUser:
    case RouteId::kAudit:
      return true;
    default:
      return false;
  }
}

constexpr int kMaxPendingAccountCalls = 16;

}  // namespace

std::optional<HttpResponse> Station::CheckFileAccess(
    const HttpRequest& request) {
  const std::string_view path = PathOf(Sv(request.target()));
  if (IsPublicFile(path)) return std::nullopt;
  if (auth_->Authenticate(Sv(request[http::field::cookie]), Now()))
    return std::nullopt;
  // Pages send the browser to the login page; anything else is refused.
  if (path == "/" || path.ends_with(".html")) {
    HttpResponse res{http::status::see_other, request.version()};
    res.set(http::field::location, "/login.html");
    res.set(http::field::cache_control, "no-store");
    res.keep_alive(request.keep_alive());
    res.prepare_payload();
    return res;
  }
  return ErrorResponse(http::status::unauthorized, "unauthenticated",
                       "log in first", request.version(), request.keep_alive());
}

void Station::HandleApi(const HttpRequest& request, const std::string& remote,
                        std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  ApiCall call;
  call.remote = remote;
  call.identity = auth_->Authenticate(Sv(request[http::field::cookie]), Now());
  const RouteMatch match =
      MatchRoute(request.method(), PathOf(Sv(request.target())));
  const bool is_public = match.route && match.route->access == Access::kPublic;
  // Without a session every path answers 401, known or not: nobody learns
  // which endpoints exist before logging in.
  if (!call.identity && !is_public) {
    return respond(ErrorResponse(http::status::unauthorized, "unauthenticated",
                                 "log in first (POST /api/login)", v, ka));
  }
  if (!match.route) {
    return respond(
        match.path_known
            ? ErrorResponse(
                  http::status::method_not_allowed, "method_not_allowed",
                  "not with " + std::string(request.method_string()), v, ka)
            : ErrorResponse(http::status::not_found, "not_found",
                            "no API endpoint " +
                                std::string(PathOf(Sv(request.target()))),
                            v, ka));
  }
  call.route = match.route;
  call.params = match.params;
  if (call.identity && !Allows(call.identity->role, call.route->access)) {
    if (IsStateChanging(request.method())) {
      auth_->Audit(call.actor(), "denied", RequestLine(request), "denied",
                   "role " + std::string(RoleName(call.identity->role)) +
                       ", needs " + std::string(AccessName(call.route->access)),
                   Now());
    }
    return respond(ErrorResponse(
        http::status::forbidden, "forbidden",
        "this needs the " + std::string(AccessName(call.route->access)) +
            " role; you are " + std::string(RoleName(call.identity->role)),
        v, ka));
  }
  if (IsStateChanging(request.method())) {
    // A page on another site must not act through the operator's browser:
    // SameSite=Strict keeps the cookie from cross-site requests, the origin
    // check and the per-session CSRF token stop the rest.
    if (!request[http::field::origin].empty() && !SameOrigin(request, tls_)) {
      return respond(ErrorResponse(http::status::forbidden, "cross_origin",
                                   "cross-origin request refused", v, ka));
    }
    if (!is_public && !security::ConstantTimeEquals(
                          Sv(request[beast::string_view(kCsrfHeader.data(),
                                                        kCsrfHeader.size())]),
                          call.identity->csrf_token)) {
      return respond(ErrorResponse(
          http::status::forbidden, "csrf",
          "missing or wrong " + std::string(kCsrfHeader) + " header", v, ka));
    }
  }
  if (IsAccountRoute(call.route->id)) {
    if (pending_account_calls_.fetch_add(1) >= kMaxPendingAccountCalls) {
      pending_account_calls_--;
      auto res = ErrorResponse(http::status::service_unavailable, "busy",
                               "too many logins at once; try again", v, ka);
      res.set(http::field::retry_after, "1");
      return respond(std::move(res));
    }
    net::post(auth_worker_, [this, request, call = std::move(call),
                             respond = std::move(respond)] {
      // Not pending once answered or failed.
      struct Done {
        std::atomic<int>& pending;
        ~Done() { pending--; }
      };
      AnswerOrFail("account handler", request.version(), respond, [&] {
        HttpResponse res;
        {
          Done done{pending_account_calls_};
          res = AnswerAccountCall(*auth_, request, call, Now());
        }
        respond(std::move(res));
      });
    });
    return;
  }
  if (call.route->id == RouteId::kPlanningMap) {
    return respond(PlanningMapResponse(request));  // Immutable: any thread.
  }
  if (call.route->id == RouteId::kRelocalize) {
    net::post(pipeline_, [this, request, call = std::move(call),
                          respond = std::move(respond)] {
      AnswerOrFail("relocalize API", request.version(), respond,
                   [&] { RelocalizeApi(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kMap3dVoxels ||
      call.route->id == RouteId::kMap3dOctomap ||
      call.route->id == RouteId::kScene3d ||
      call.route->id == RouteId::kGasMap3d ||
      call.route->id == RouteId::kFeatureMapPly ||
      call.route->id == RouteId::kFeatureMapPcd) {
    return respond(Site3dResponse(request, call));  // Thread-safe.
  }
  if (call.route->id == RouteId::kPlan ||
      call.route->id == RouteId::kRobotGoal ||
      call.route->id == RouteId::kRobotExplore) {
    net::post(pipeline_, [this, request, call = std::move(call),
                          respond = std::move(respond)] {
      AnswerOrFail("mission API", request.version(), respond,
                   [&] { MissionApi(request, call, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kReadingsExport) {
    net::post(pipeline_, [this, request, respond = std::move(respond)] {
      AnswerOrFail("readings export", request.version(), respond,
                   [&] { StartReadingsExport(request, respond); });
    });
    return;
  }
  if (call.route->id == RouteId::kAlarmsExport) {
    net::post(pipeline_, [this, request, respond = std::move(respond)] {
      AnswerOrFail("alarm export", request.version(), respond,
                   [&] { StartAlarmExport(request, respond); });
    });
    return;
  }
  // The database and state live on the pipeline thread; answer from there.
  net::post(pipeline_, [this, request, call = std::move(call),
                        respond = std::move(respond)] {
    AnswerOrFail("API handler", request.version(), respond,
                 [&] { respond(PipelineApi(request, call)); });
  });
}

void Station::StartAlarmExport(const HttpRequest& request,
                               std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string_view target = Sv(request.target());
  const auto q = target.find('?');
  const std::string_view query =
      q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
  auto refuse = [&](const Error& e) {
    counters_.api_bad_parameters++;
    respond(ErrorResponse(http::status::bad_request, e.code, e.message, v, ka));
  };
  const auto format_name = QueryValue(query, "format");
  if (!format_name) {
    return refuse(
        {"bad_parameter", "format is required: csv, geojson, kml or cap"});
  }
  auto format = ParseExportFormat(*format_name);
  if (!format) return refuse(format.error());
  AlarmQueryOptions options;
  options.paging = false;
  options.other_keys = {"format"};
  auto filter = ParseAlarmQuery(query, options);
  if (!filter) return refuse(filter.error());

  const Time now = Now();
  std::string name_time = FormatIso8601(now).substr(0, 19);
  for (char& c : name_time) {
    if (c == ':') c = '-';
  }
  // The writer is made on the spool file's stream at 'begin'.
  struct State {
    storage::AlarmQuery query;
    std::unique_ptr<AlarmExportWriter> writer;
  };
  auto state = std::make_shared<State>();
  state->query = *filter;
  ExportSource source;
  source.what = "alarm export";
  source.content_type = std::string(ExportContentType(*format));
  source.filename = "canary-alarms-" + name_time + "." +
                    std::string(ExportFileExtension(*format));
  source.begin = [state, format = *format, now](std::ostream& out) {
    ExportContext context;
    context.now = now;
    state->writer = MakeAlarmExportWriter(format, context, &out);
    state->writer->Begin();
  };
  source.next_page = [this, state](std::ostream&) -> Result<ExportPage> {
    constexpr int64_t kPage = 1000;
    state->query.limit = kPage;
    auto page = store_.ListAlarms(state->query);
    if (!page) {
      storage_health_.Failed(page.error().message);
      return Unexpected{page.error()};
    }
    for (const auto& a : *page) state->writer->Write(a);
    const bool more = static_cast<int64_t>(page->size()) == kPage;
    if (more) state->query.before_id = page->back().id;
    return ExportPage{static_cast<int64_t>(page->size()), more};
  };
  source.end = [state](std::ostream&) { state->writer->End(); };
  source.done = [this, format = *format](bool ok, int64_t rows) {
    if (!ok) {
      counters_.alarm_exports_failed++;
      return;
    }
    counters_.alarm_exports++;
    CANARY_LOG(Info) << "alarm export: " << rows << " alarms as "
                     << ExportFileExtension(format);
  };
  StartExport(pipeline_, std::move(source), v, ka, std::move(respond));
}

HttpResponse Station::GasMapsList(const HttpRequest& request) {
  Json gases = Json::array();
  for (const auto& m : gas_maps_.List()) {
    gases.push_back({{"gas", m.gas},
                     {"unit", m.unit},
                     {"readings", m.readings},
                     {"flagged_readings", m.flagged_readings},
                     {"version", m.version},
                     {"bounds_m",
                      {{"min_x", m.min_x_m},
                       {"min_y", m.min_y_m},
                       {"max_x", m.max_x_m},
                       {"max_y", m.max_y_m}}}});
  }
  const auto& k = config_.gas_maps.kernel;
  return JsonResponse(http::status::ok,
                      Dump({{"gases", std::move(gases)},
                            {"method", "Kernel DM+V (Lilienthal et al. 2009)"},
                            {"kernel_width_m", k.kernel_width_m},
                            {"cell_size_m", k.cell_size_m},
                            {"recency_decay_per_s", k.recency_decay_per_s}}),
                      request.version(), request.keep_alive());
}

HttpResponse Station::GasMapJson(const HttpRequest& request,
                                 const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& gas = call.params.at(0);
  if (gas.empty() || gas.size() > 16 ||
      gas.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvw"
                            "xyz0123456789") != std::string::npos) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "a gas name is letters and digits, like H2S", v, ka);
  }
  const mapping::GasThresholds* t = gas_alarms_->ThresholdsFor(gas);
  // Sources are where the mean reaches half the A1 level (in the map's
  // unit); oxygen's hazard is a low value, so it has none.
  double floor = 0;
  if (t != nullptr && t->oxygen) {
    floor = std::nan("");
  } else if (t != nullptr) {
    floor = 0.5 * t->a1;
  }
  auto map = gas_maps_.Render(gas, floor);
  if (!map) {
    return ErrorResponse(map.error().code == "unknown_gas"
                             ? http::status::not_found
                             : http::status::unprocessable_entity,
                         map.error().code, map.error().message, v, ka);
  }
  const auto& m = **map;
  const auto& r = m.raster;
  auto floats = [](const std::vector<double>& in) {
    std::vector<float> out(in.begin(), in.end());
    return out;
  };
  auto sources = [&](const std::vector<mapping::GasHotSpot>& spots) {
    Json out = Json::array();
    for (const auto& s : spots) {
      const auto g = site_frame_->frame().ToGeodetic(s.x_m, s.y_m, 0);
      out.push_back({{"x_m", std::round(s.x_m * 100) / 100},
                     {"y_m", std::round(s.y_m * 100) / 100},
                     {"value", s.value},
                     {"confidence", s.confidence},
                     {"lat_deg", g.lat_deg},
                     {"lon_deg", g.lon_deg},
                     {"mgrs", geo::ToMgrs(g.lat_deg, g.lon_deg).value_or("")}});
    }
    return out;
  };
  Json thresholds = nullptr;
  if (t != nullptr && t->unit == m.unit) {
    thresholds = {{"a1", t->a1},
                  {"a2", t->a2},
                  {"idlh", t->idlh ? Json(*t->idlh) : Json(nullptr)},
                  {"direction", t->oxygen ? "o2" : "rising"}};
  }
  Json body = {{"gas", m.gas},
               {"unit", m.unit},
               {"version", m.version},
               {"readings", m.readings},
               {"flagged_readings", m.flagged_readings},
               {"kernel_width_m", config_.gas_maps.kernel.kernel_width_m},
               {"origin_x_m", r.origin_x_m},
               {"origin_y_m", r.origin_y_m},
               {"cell_size_m", r.cell_size_m},
               {"width", r.width},
               {"height", r.height},
               {"row_order", "row 0 at the lowest y, x fastest"},
               {"background_mean", r.background_mean},
               {"background_variance", r.background_variance},
               {"mean", floats(r.mean)},
               {"variance", floats(r.variance)},
               {"confidence", floats(r.confidence)},
               {"thresholds", thresholds},
               {"suspected_sources",
                {{"mean", sources(m.mean_sources)},
                 {"variance", sources(m.variance_sources)}}}};
  return JsonResponse(http::status::ok, Dump(body), v, ka);
}

HttpResponse Station::AlarmWithHistory(const HttpRequest& request,
                                       const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const auto id = ParseAlarmId(call.params.at(0));
  if (!id) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  auto alarm = store_.FindAlarm(*id);
  auto steps = store_.ListAlarmEvents(*id);
  if (!alarm || !steps) {
    const std::string m = alarm ? steps.error().message : alarm.error().message;
    storage_health_.Failed(m);
    return ErrorResponse(http::status::service_unavailable, "storage_error", m,
                         v, ka);
  }
  if (!alarm->has_value()) {
    return ErrorResponse(http::status::not_found, "not_found",
                         "no alarm " + call.params.at(0), v, ka);
  }
  Json history = Json::array();
  for (const auto& e : *steps) {
    history.push_back(
        {{"type", e.type},
         {"time", FormatIso8601(e.time)},
         {"level", e.level},
         {"value", e.value},
         {"x_m", e.position_known ? Json(e.x_m) : Json(nullptr)},
         {"y_m", e.position_known ? Json(e.y_m) : Json(nullptr)},
         {"user", e.user.empty() ? Json(nullptr) : Json(e.user)}});
  }
  Json j = AlarmJson(**alarm);
  j["history"] = std::move(history);
  return JsonResponse(http::status::ok, Dump({{"alarm", std::move(j)}}), v, ka);
}

HttpResponse Station::AlarmCap(const HttpRequest& request,
                               const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& id_text = call.params.at(0);
  const auto id = ParseAlarmId(id_text);
  if (!id) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  auto alarm = store_.FindAlarm(*id);
  if (!alarm) {
    storage_health_.Failed(alarm.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         alarm.error().message, v, ka);
  }
  if (!alarm->has_value()) {
    return ErrorResponse(http::status::not_found, "not_found",
                         "no alarm " + id_text, v, ka);
  }
  std::ostringstream out;
  ExportContext context;
  context.now = Now();
  context.identifier = context.sender + "-alarm-" + id_text;
  auto writer = MakeAlarmExportWriter(ExportFormat::kCap, context, &out);
  writer->Begin();
  writer->Write(**alarm);
  writer->End();
  return DownloadResponse(ExportContentType(ExportFormat::kCap), out.str(),
                          "canary-alarm-" + id_text + ".cap.xml", v, ka);
}

HttpResponse Station::AcknowledgeAlarm(const HttpRequest& request,
                                       const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string& id_text = call.params.at(0);
  const auto parsed_id = ParseAlarmId(id_text);
  if (!parsed_id) {
    counters_.api_bad_parameters++;
    return ErrorResponse(http::status::bad_request, "bad_parameter",
                         "the alarm id is a number", v, ka);
  }
  const int64_t id = *parsed_id;
  const Time now = Now();
  if (auto s = store_.AcknowledgeAlarm(id, call.actor().name, now); !s) {
    const auto& e = s.error();
    if (e.code != "not_found" && e.code != "already_acknowledged")
      storage_health_.Failed(e.message);
    auth_->Audit(call.actor(), "alarm_ack", id_text, "failed", e.message, now);
    return ErrorResponse(e.code == "not_found" ? http::status::not_found
                         : e.code == "already_acknowledged"
                             ? http::status::conflict
                             : http::status::service_unavailable,
                         e.code, e.message, v, ka);
  }
  auto alarm = store_.FindAlarm(id);
  if (!alarm || !alarm->has_value()) {
    storage_health_.Failed(alarm ? "the acknowledged alarm is gone"
                                 : alarm.error().message);
    return ErrorResponse(http::status::service_unavailable, "storage_error",
                         "acknowledged, but cannot read the alarm back", v, ka);
  }
  storage::AlarmRecord a = **alarm;
  // The acknowledgement in the alarm's history, and its lifecycle: a
  // latched alarm whose gas is gone clears now, and one nobody watches.
  gas_alarms_->Acknowledge(a, now);
  const mapping::AlarmPosition peak{a.peak_x_m, a.peak_y_m, a.peak_z_m,
                                    a.peak_position_known};
  alarms_->RecordStep(a, "acknowledged", now, a.peak_value, peak, a.acked_by);
  if (a.state == "cleared" && a.cleared == now) {
    alarms_->RecordStep(a, "cleared", now, a.peak_value, peak, "");
  }
  CANARY_LOG(Info) << "alarm " << id << " (" << a.gas << " " << a.level
                   << ", robot " << a.robot << ") acknowledged by "
                   << a.acked_by;
  auth_->Audit(call.actor(), "alarm_ack", id_text, "ok",
               a.gas + " " + a.level + " robot " + a.robot, now);
  const Json j = AlarmJson(a);
  Broadcast(Dump({{"type", "alarm_ack"}, {"alarm", j}}), true);
  return JsonResponse(http::status::ok, Dump({{"alarm", j}}), v, ka);
}

HttpResponse Station::ProvisionRobotApi(const HttpRequest& request,
                                        const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const Json body = Json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("id") ||
      !body["id"].is_string()) {
    return ErrorResponse(http::status::bad_request, "bad_request",
                         "body must be {\"id\": ID, \"kind\": ugv|uav} or "
                         "{\"id\": ID, \"rotate\": true}",
                         v, ka);
  }
  const std::string id = body["id"].get<std::string>();
  const bool rotate = body.value("rotate", false) == true;
  std::string kind = body.value("kind", std::string());
  if (!robot_link::IsValidRobotId(id)) {
    return ErrorResponse(http::status::bad_request, "bad_robot_id",
                         "robot ids are 1..32 of [A-Za-z0-9_-]", v, ka);
  }
  if (rotate) {
    auto existing = store_.FindRobot(id);
    if (!existing || !existing->has_value()) {
      return ErrorResponse(http::status::not_found, "not_found",
                           "robot '" + id + "' is unknown", v, ka);
    }
    kind = (*existing)->kind;
  } else if (kind != "ugv" && kind != "uav") {
    return ErrorResponse(http::status::bad_request, "bad_kind",
                         "kind must be ugv or uav", v, ka);
  }
  auto token = security::GenerateToken();
  if (!token) {
    return ErrorResponse(http::status::service_unavailable, "crypto",
                         token.error().message, v, ka);
  }
  const Time now = Now();
  if (auto s = store_.ProvisionRobot(id, kind, security::Sha256Hex(*token), now,
                                     rotate);
      !s) {
    auth_->Audit(call.actor(), rotate ? "robot_rotate" : "robot_add", id,
                 "failed", s.error().message, now);
    return ErrorResponse(s.error().code == "exists" ? http::status::conflict
                                                    : http::status::bad_request,
                         s.error().code, s.error().message, v, ka);
  }
  auth_->Audit(call.actor(), rotate ? "robot_rotate" : "robot_add", id, "ok",
               kind, now);
  CANARY_LOG(Info) << "robot " << id << " (" << kind << ") "
                   << (rotate ? "has a new token" : "provisioned") << " by "
                   << call.actor().name;
  // The token is shown this once; the station keeps only its hash.
  return JsonResponse(rotate ? http::status::ok : http::status::created,
                      Dump({{"id", id}, {"kind", kind}, {"token", *token}}), v,
                      ka);
}

void Station::CloseEndedDashboardSessions() {
  const Time now = Now();
  for (const auto& [id, weak] : live_) {
    auto s = weak.lock();
    if (s && !auth_->SessionValid(s->principal(), now)) {
      CANARY_LOG(Info) << "dashboard " << s->remote()
                       << ": its login session ended; closing";
      s->Close(websocket::close_code::policy_error, "session ended");
    }
  }
}

HttpResponse Station::PipelineApi(const HttpRequest& request,
                                  const ApiCall& call) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string target(request.target());
  const auto q = target.find('?');
  const std::string query = q == std::string::npos ? "" : target.substr(q + 1);
  const RouteId route = call.route->id;
  if (route == RouteId::kPostCommand) return PostCommand(request, call);
  if (route == RouteId::kSensors || route == RouteId::kSensorHistory ||
      route == RouteId::kSensorBump || route == RouteId::kSensorCompare) {
    return SensorApi(request, call);
  }
  if (route == RouteId::kAcknowledgeAlarm)
    return AcknowledgeAlarm(request, call);
  if (route == RouteId::kAlarmCap) return AlarmCap(request, call);
  if (route == RouteId::kAlarm) return AlarmWithHistory(request, call);
  if (route == RouteId::kGasMaps) return GasMapsList(request);
  if (route == RouteId::kGasMap) return GasMapJson(request, call);
  if (route == RouteId::kMissions) return MissionsList(request);
  if (route == RouteId::kProvisionRobot)
    return ProvisionRobotApi(request, call);
  if (route == RouteId::kCommands) {
    bool bad = false;
    const int64_t limit = QueryInt(query, "limit", &bad).value_or(100);
    const std::string robot = QueryString(query, "robot");
    if (bad || limit < 1 || limit > 1000 ||
        (!robot.empty() && !robot_link::IsValidRobotId(robot))) {
      return ErrorResponse(http::status::bad_request, "bad_parameter",
                           "limit must be 1..1000 and robot a robot id", v, ka);
    }
    auto list = store_.ListCommands(robot, limit);
    if (!list) {
      storage_health_.Failed(list.error().message);
      return ErrorResponse(http::status::service_unavailable, "storage_error",
                           list.error().message, v, ka);
    }
    Json arr = Json::array();
    for (const auto& c : *list) arr.push_back(CommandJson(c));
    return JsonResponse(http::status::ok, Dump({{"commands", std::move(arr)}}),
                        v, ka);
  }
  if (route == RouteId::kHealth)
    return JsonResponse(http::status::ok, Dump(HealthJson()), v, ka);
  if (route == RouteId::kOccupancyPgm || route == RouteId::kOccupancyYaml) {
    auto image = mapping::RenderMapServerImage(grid_);
    if (!image) {
      return ErrorResponse(image.error().code == "empty_map"
                               ? http::status::not_found
                               : http::status::unprocessable_entity,
                           image.error().code, image.error().message, v, ka);
    }
    std::ostringstream out;
    if (route == RouteId::kOccupancyPgm) {
      mapping::WritePgm(*image, out);
      return DownloadResponse("image/x-portable-graymap", std::move(out).str(),
                              "occupancy.pgm", v, ka);
    }
    mapping::WriteMapServerYaml(*image, "occupancy.pgm", out);
    return DownloadResponse("application/yaml", std::move(out).str(),
                            "occupancy.yaml", v, ka);
  }
  if (route == RouteId::kTrajectoryTum) {
    const auto it = robots_.find(call.params[0]);
    if (it == robots_.end()) {
      return ErrorResponse(http::status::not_found, "unknown_robot",
                           "no robot " + call.params[0], v, ka);
    }
    if (it->second.slam_trajectory.empty()) {
      return ErrorResponse(
          http::status::not_found, "no_trajectory",
          "robot " + call.params[0] + " has no SLAM trajectory yet", v, ka);
    }
    return DownloadResponse("text/plain; charset=utf-8",
                            TumTrajectory(it->second.slam_trajectory),
                            call.params[0] + "-trajectory.tum", v, ka);
  }
  if (route == RouteId::kRobots) {
    Json arr = Json::array();
    for (const auto& [id, r] : robots_) arr.push_back(RobotViewJson(r));
    return JsonResponse(http::status::ok, Dump({{"robots", std::move(arr)}}), v,
                        ka);
  }
  if (route == RouteId::kAlarms) {
    auto filter = ParseAlarmQuery(query);
    if (!filter) {
      counters_.api_bad_parameters++;
      return ErrorResponse(http::status::bad_request, filter.error().code,
                           filter.error().message, v, ka);
    }
    const int64_t limit = filter->limit;
    const int64_t offset = filter->offset;
    auto alarms = store_.ListAlarms(*filter);
    auto total = store_.CountAlarms(*filter);
    if (!alarms || !total) {
      storage_health_.Failed(alarms ? total.error().message
                                    : alarms.error().message);
      return ErrorResponse(
          http::status::service_unavailable, "storage_error",
          alarms ? total.error().message : alarms.error().message, v, ka);
    }
    Json arr = Json::array();
    for (const auto& a : *alarms) arr.push_back(AlarmJson(a));
    return JsonResponse(http::status::ok,
                        Dump({{"alarms", std::move(arr)},
                              {"total", *total},
                              {"limit", limit},
                              {"offset", offset}}),
                        v, ka);
  }
  return ErrorResponse(http::status::internal_server_error, "internal",
                       "no handler for " + std::string(call.route->pattern), v,
                       ka);
}

}  // namespace canary::server
