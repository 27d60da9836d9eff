// Station, the robot link (/robot): upgrades and their limits, sessions,
// decoding, hello, seq and ack, time sync, silent links. Becoming server/link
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
#include "server/api/api_gate.h"
#include "server/api/export_job.h"
#include "server/api/query_params.h"
#include "server/api/spool_file.h"
#include "server/app/station.h"
#include "server/app/station_internal.h"
#include "server/app/traffic_capture.h"
#include "server/core/wall_clock.h"
#include "server/link/hello_check.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;
using station_internal::kCorrectionsLoaded;
using station_internal::kMaxGasesPerRobot;
using station_internal::kMaxGasSensorsPerRobot;
using station_internal::kMaxPlausibleSpeedMps;
using station_internal::kMaxQueuedScans;
using station_internal::kTimeSyncPeriod;
using station_internal::RefuseUpgrade;
using station_internal::Sv;

void Station::HandleUpgrade(AnyStream&& socket, HttpRequest request) {
  auto admitted = AdmitUpgrade(request, *auth_, tls_, Now());
  if (auto* refusal = std::get_if<HttpResponse>(&admitted)) {
    return RefuseUpgrade(std::move(socket), std::move(*refusal));
  }
  const UpgradeAdmission& upgrade = std::get<UpgradeAdmission>(admitted);
  const std::string refusal =
      links_.Refusal(socket.RemoteAddress(), upgrade.kind);
  if (!refusal.empty()) {
    CANARY_LOG(Warning) << "WebSocket refused: " << refusal;
    return RefuseUpgrade(
        std::move(socket),
        ErrorResponse(http::status::service_unavailable, "too_many_connections",
                      refusal, request.version(), false));
  }
  if (shutting_down_) return;  // Dropping the socket refuses the upgrade.
  auto session = std::make_shared<WebSocketSession>(
      std::move(socket), upgrade.kind, shared_from_this(), upgrade.limits);
  if (upgrade.viewer) session->set_principal(upgrade.viewer->session_sha256);
  session->Run(std::move(request));
}

void Station::OnOpen(const std::shared_ptr<WebSocketSession>& session) {
  links_.Opened(session, std::chrono::steady_clock::now());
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
      live_.Add(session);
      SendLiveSnapshot(session);
    });
  }
}

void Station::OnClosed(uint64_t session_id, ChannelKind kind) {
  links_.Closed(session_id);
  net::post(pipeline_, [this, session_id, kind] {
    if (kind == ChannelKind::kLive) {
      live_.Remove(session_id);
      CANARY_LOG(Info) << "dashboard disconnected (session " << session_id
                       << ")";
      return;
    }
    RobotState* robot = robots_.Unbind(session_id);
    if (robot == nullptr) {
      CANARY_LOG(Info) << "robot link closed (session " << session_id
                       << "; it had not said hello or had been replaced)";
      return;
    }
    CANARY_LOG(Info) << "robot " << robot->view.id << " disconnected";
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
    RobotState* bound = robots_.OfSession(session->id());
    if (bound != nullptr && bound->view.id == facts.robot) {
      RobotState& robot = *bound;
      if (!robot.seq.Decide(*facts.seq)) {
        // A resend of a message decided before: refused again, counted
        // as the duplicate it is.
        robot.view.duplicates++;
        counters_.duplicates_dropped++;
        return;
      }
    }
  }
  // A newer robot's message type: named after the sensor it came from,
  // when the hello listed that sensor with a type this station lacks.
  if (error.code == "unknown_type" && !facts.sensor_id.empty()) {
    if (const RobotState* bound = robots_.OfSession(session->id())) {
      for (const auto& s : bound->view.declared_sensors) {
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
  if (RobotState* bound = robots_.OfSession(session->id())) {
    bound->view.rejected_by_code[error.code]++;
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

void Station::HandleRobotMessage(
    const std::shared_ptr<WebSocketSession>& session,
    robot_link::RobotMessage message, Time received) {
  const auto& env = message.envelope;
  if (std::holds_alternative<robot_link::Hello>(message.payload)) {
    HandleHello(session, message, received);
    return;
  }
  RobotState* bound = robots_.OfSession(session->id());
  if (bound == nullptr) {
    return Reject(session, {"hello_required", "send hello before " + env.type},
                  env.seq);
  }
  if (bound->view.id != env.robot) {
    return Reject(
        session,
        {"robot_mismatch", "this link belongs to robot '" + bound->view.id +
                               "', not '" + env.robot + "'"},
        env.seq);
  }
  RobotState& robot = *bound;
  if (!robot_link::IsSequenced(message.payload)) {
    robot.view.last_seen = received;
    if (const auto* reply =
            std::get_if<robot_link::TimeReply>(&message.payload)) {
      HandleTimeReply(robot, *reply, received);
    }
    return;  // Heartbeats only keep the link alive.
  }
  // Decided, whether accepted or refused: the ack covers it either way, so a
  // robot does not resend a message the station refuses.
  if (!robot.seq.Decide(env.seq)) {
    // Already had it: a resend after a reconnect. Dropped quietly and
    // acknowledged again, so the robot can let it go.
    robot.view.duplicates++;
    counters_.duplicates_dropped++;
    return;
  }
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
        (!robot.gas.sensor_flags.contains(gas->sensor_id) &&
         robot.gas.sensor_flags.size() >= kMaxGasSensorsPerRobot)) {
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
  if (const RobotState* existing = robots_.OfSession(session->id());
      existing != nullptr && existing->view.id != env.robot) {
    return Reject(session,
                  {"robot_mismatch", "this link already belongs to robot '" +
                                         existing->view.id + "'"},
                  env.seq);
  }
  // Authentication: the token's hash must match the provisioned one.
  auto record = store_.FindRobot(env.robot);
  if (!record) storage_health_.Failed(record.error().message);
  const std::string why = HelloRefusal(env.robot, hello, record);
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
    links_.Refused(session->id());
    return;
  }
  RobotState* found = robots_.FindOrAdd(env.robot);
  if (found == nullptr) {
    return Reject(session,
                  {"too_many_robots", "the station tracks at most 64 robots"},
                  env.seq);
  }
  RobotState& robot = *found;
  // One live session per robot: the newer link wins (a robot that lost its
  // link reconnects before the old TCP connection times out).
  const uint64_t previous = robot.session_id;
  if (auto old = robots_.Bind(robot, session)) {
    old->Close(websocket::close_code::policy_error,
               "replaced by a newer connection");
  }
  if (previous != 0 && previous != session->id()) {
    CANARY_LOG(Info) << "robot " << env.robot
                     << ": new connection replaces session " << previous;
  }
  links_.Welcomed(session->id());
  session->Grant(robot_link::kMaxBinaryFrameBytes,
                 WebSocketLimits{}.max_messages_in_flight);
  if (hello.boot_id != robot.boot_id) {
    // A boot this station has not seen in this run: continue from what the
    // database remembers of it (a station restart), else from the start.
    const auto& stored = **record;
    robot.seq.ContinueBoot(stored.boot_id == hello.boot_id ? stored.last_seq
                                                           : 0);
    robot.track.Reset();
    robot.fusion.reset();
    robot.last_raw_odometry.reset();
    robot.clock.Reset();  // Maybe a new clock.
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
    robot.gas.Forget();
    site_frame_->ForgetRobot(env.robot);  // Poses of a frame now gone.
  }
  robot.boot_id = hello.boot_id;
  // A robot whose software restarted with saved state keeps its boot (and
  // sequence) but its odometry may start afresh: no speed check across it.
  robot.last_raw_odometry.reset();
  robot.seq.Welcome(
      alarms_->AckLimit(robot.view.id, robot.boot_id, robot.seq.decided()));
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
  counters_.messages_accepted++;
  storage::RobotRecord seen;
  seen.id = env.robot;
  seen.kind = robot_link::RobotKindName(hello.kind);
  seen.first_seen = seen.last_seen = received;
  if (auto s = store_.UpsertRobot(seen); !s) {
    storage_health_.Failed(s.error().message);
    CANARY_LOG(Error) << "storing robot " << env.robot
                      << " failed: " << s.error().message;
  }
  if (auto s = store_.SaveLastSeq(env.robot, robot.boot_id, robot.seq.acked());
      !s) {
    storage_health_.Failed(s.error().message);
  } else {
    robot.seq.Saved(robot.seq.acked());
  }
  CANARY_LOG(Info) << "robot " << env.robot << " ("
                   << robot_link::RobotKindName(hello.kind) << ", "
                   << hello.sensors.size() << " sensors"
                   << (hello.software.empty() ? "" : ", " + hello.software)
                   << ") authenticated from " << session->remote() << "; boot "
                   << hello.boot_id << " continues after seq "
                   << robot.seq.decided();
  SendToRobot(session, robot_link::EncodeWelcome({CANARY_VERSION, env.robot,
                                                  robot.seq.acked(), Now()}));
  robot.clock.Sent(std::chrono::steady_clock::now());
  SendToRobot(session, robot_link::EncodeTimeSync(ToUnixSeconds(Now())));
  commands_->Reconnected(robot.view.id);
}

void Station::HandleTimeReply(RobotState& robot,
                              const robot_link::TimeReply& reply,
                              Time received) {
  const bool first = !robot.clock.has_estimate();
  if (!robot.clock.AddReply(reply, received)) return;
  robot.view.clock_offset_s = robot.clock.OffsetAt(received);
  robot.view.clock_rate = robot.clock.rate();
  robot.view.rtt_s = robot.clock.rtt_s();
  if (first && robot.view.clock_offset_s &&
      std::abs(*robot.view.clock_offset_s) > 1.0) {
    CANARY_LOG(Warning) << "robot " << robot.view.id << ": clock differs by "
                        << *robot.view.clock_offset_s
                        << " s from the station's; stamps are corrected";
  }
}

void Station::SendTimeSyncs() {
  const auto now = std::chrono::steady_clock::now();
  for (auto& [id, r] : robots_) {
    if (r.session_id == 0 || !r.clock.SyncDue(now, kTimeSyncPeriod)) continue;
    if (auto s = r.session.lock()) {
      r.clock.Sent(now);
      SendToRobot(s, robot_link::EncodeTimeSync(ToUnixSeconds(Now())));
    }
  }
}

void Station::CloseSilentLinks() {
  for (const auto& s : links_.TakeSilent(std::chrono::steady_clock::now())) {
    CANARY_LOG(Warning) << "closing robot link from " << s->remote()
                        << ": no hello within "
                        << std::chrono::duration_cast<std::chrono::seconds>(
                               links_.limits().hello_timeout)
                               .count()
                        << " s";
    s->Close(websocket::close_code::policy_error, "hello required");
  }
}

}  // namespace canary::server
