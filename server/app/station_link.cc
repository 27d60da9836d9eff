// Station, the robot link (/robot): upgrades and their limits, sessions,
// decoding, hello, seq and ack, time sync, silent links. Becoming server/link
// (issue 25).

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <cmath>
#include <cstdlib>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"
#include "server/api/api_gate.h"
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
  hello_->Handle(session, message, received);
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
