#include "server/link/robot_link_handler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <type_traits>
#include <variant>

#include "common/logging.h"

namespace canary::server {

namespace websocket = boost::beast::websocket;

namespace {

std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

}  // namespace

RobotLinkHandler::RobotLinkHandler(RobotLinkOptions options, Deps deps)
    : options_(options),
      deps_(std::move(deps)),
      hello_(HelloHandler::Deps{
          deps_.robots, deps_.links, deps_.store, deps_.health, deps_.alarms,
          deps_.sensors, deps_.site_frame, deps_.commands, deps_.clock,
          deps_.version, &counters_.auth_failures, &counters_.messages_accepted,
          [this](const std::shared_ptr<WebSocketSession>& session,
                 const Error& error,
                 std::optional<uint64_t> seq) { Reject(session, error, seq); },
          [this](const std::shared_ptr<WebSocketSession>& session,
                 std::string frame) { Send(session, std::move(frame)); },
          deps_.new_boot}) {}

void RobotLinkHandler::Handle(const std::shared_ptr<WebSocketSession>& session,
                              Result<robot_link::RobotMessage> decoded,
                              const robot_link::FrameFacts& facts,
                              Time received) {
  if (!decoded) return RejectUndecodable(session, decoded.error(), facts);
  HandleMessage(session, *decoded, received);
}

void RobotLinkHandler::RejectUndecodable(
    const std::shared_ptr<WebSocketSession>& session, const Error& error,
    const robot_link::FrameFacts& facts) {
  // A sequenced message refused for its payload, under a whole envelope of
  // this link's robot, is decided: the ack covers it, so the robot does not
  // resend it forever. Nothing else moves the decided seq: an unsequenced,
  // unreadable or other-version frame carrying a high seq would make every
  // later message look like a resend (a warning dropped as a duplicate).
  if (facts.decides_seq && facts.seq) {
    RobotState* bound = deps_.robots->OfSession(session->id());
    if (bound != nullptr && bound->view.id == facts.robot &&
        !bound->seq.Decide(*facts.seq)) {
      // A resend of a message decided before: refused again, counted as
      // the duplicate it is.
      bound->view.duplicates++;
      counters_.duplicates_dropped++;
      return;
    }
  }
  // A newer robot's message type: named after the sensor it came from,
  // when the hello listed that sensor with a type this station lacks.
  if (error.code == "unknown_type" && !facts.sensor_id.empty()) {
    if (const RobotState* bound = deps_.robots->OfSession(session->id())) {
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

void RobotLinkHandler::Reject(const std::shared_ptr<WebSocketSession>& session,
                              const Error& error, std::optional<uint64_t> seq) {
  counters_.messages_rejected++;
  const uint64_t n = ++rejected_by_code_[error.code];
  // Per robot too, once the link has said who it is (robot_mismatch
  // excepted: it is not that robot's message).
  if (RobotState* bound = deps_.robots->OfSession(session->id())) {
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
  Send(session, robot_link::EncodeError(error, seq),
       /*must_deliver=*/error.code == "auth_failed");
}

void RobotLinkHandler::Send(const std::shared_ptr<WebSocketSession>& session,
                            std::string frame, bool must_deliver) {
  if (deps_.sending) deps_.sending(session->id(), frame);
  session->Send(std::make_shared<const std::string>(std::move(frame)),
                must_deliver);
}

bool RobotLinkHandler::SendCommand(const storage::CommandRecord& c) {
  const RobotState* robot = deps_.robots->Find(c.robot);
  // A link that closed (unbound) may not be gone yet: nothing into it.
  if (robot == nullptr || robot->session_id == 0) return false;
  auto session = robot->session.lock();
  if (!session) return false;
  auto args = robot_link::DecodeCommandArgs(c.command, c.args_json);
  if (!args) {
    CANARY_LOG(Error) << "command " << c.id << " not sent: its arguments "
                      << "do not decode: " << args.error().message;
    return false;
  }
  Send(session,
       robot_link::EncodeCommand({std::to_string(c.id), *args, c.created}),
       /*must_deliver=*/true);
  counters_.commands_sent++;
  return true;
}

void RobotLinkHandler::HandleMessage(
    const std::shared_ptr<WebSocketSession>& session,
    const robot_link::RobotMessage& message, Time received) {
  const auto& env = message.envelope;
  if (std::holds_alternative<robot_link::Hello>(message.payload)) {
    return hello_.Handle(session, message, received);
  }
  RobotState* bound = deps_.robots->OfSession(session->id());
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
  const Handlers& h = deps_.handlers;
  auto run = [&](const auto& handler, const auto& payload) {
    if (handler) handler(robot, env, payload, received);
  };
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, robot_link::Odometry>) {
          run(h.odometry, p);
        } else if constexpr (std::is_same_v<T, robot_link::LaserScanMessage>) {
          run(h.scan, p);
        } else if constexpr (std::is_same_v<T, robot_link::GasReading>) {
          run(h.gas, p);
        } else if constexpr (std::is_same_v<T, robot_link::GpsFix>) {
          run(h.gps, p);
        } else if constexpr (std::is_same_v<T, robot_link::Heading>) {
          robot.view.heading_rad = p.yaw_rad;
          if (robot.fusion) robot.fusion->AddCompass(p.yaw_rad);
        } else if constexpr (std::is_same_v<T, robot_link::RobotStatus>) {
          robot.view.status = p;
          robot.dirty = true;
        } else if constexpr (std::is_same_v<T, robot_link::Imu>) {
          robot.view.imu = p;
        } else if constexpr (std::is_same_v<T, robot_link::Warning>) {
          run(h.warning, p);
        } else if constexpr (std::is_same_v<T,
                                            robot_link::CommandStateReport>) {
          if (auto refused = deps_.commands->Report(robot.view.id, p)) {
            Reject(session, *refused, env.seq);
          }
        } else if constexpr (std::is_same_v<T, robot_link::StereoFrame>) {
          robot.view.stereo_frames++;
          robot.view.bulk_bytes += p.left.size() + p.right.size();
          run(h.stereo, p);
        } else if constexpr (std::is_same_v<T, robot_link::PointCloud>) {
          robot.view.point_clouds++;
          robot.view.bulk_bytes += p.values.size() * sizeof(float);
          run(h.cloud, p);
        }
      },
      message.payload);
}

std::optional<Error> RobotLinkHandler::Implausible(
    const RobotState& robot, const robot_link::RobotMessage& message) const {
  const auto& env = message.envelope;
  if (const auto* odom = std::get_if<robot_link::Odometry>(&message.payload)) {
    if (robot.last_raw_odometry) {
      const auto& last = *robot.last_raw_odometry;
      const double dt_s =
          std::chrono::duration<double>(env.stamp - last.stamp).count();
      const double d_m = std::hypot(odom->x_m - last.x_m, odom->y_m - last.y_m);
      if (dt_s >= 0 &&
          d_m > options_.max_plausible_speed_mps * std::max(dt_s, 0.02)) {
        return Error{"implausible_motion", "odometry moved " +
                                               std::to_string(d_m) + " m in " +
                                               std::to_string(dt_s) + " s"};
      }
    }
  }
  if (const auto* gas = std::get_if<robot_link::GasReading>(&message.payload)) {
    if (!robot.view.gas.contains(gas->gas) &&
        robot.view.gas.size() >= options_.max_gases_per_robot) {
      return Error{"too_many_gases",
                   "a robot may report at most " +
                       std::to_string(options_.max_gases_per_robot) + " gases"};
    }
    // Channels counted whether or not their gas has alarm thresholds: each
    // one is state the station keeps (its calibration state, its flags).
    const std::size_t max_sensors = options_.max_gas_sensors_per_robot;
    if ((!deps_.gas_alarms->HasChannel(robot.view.id, gas->sensor_id,
                                       gas->gas) &&
         deps_.gas_alarms->channels(robot.view.id) >= max_sensors) ||
        (!robot.gas.sensor_flags.contains(gas->sensor_id) &&
         robot.gas.sensor_flags.size() >= max_sensors)) {
      return Error{"too_many_sensors", "a robot may report at most " +
                                           std::to_string(max_sensors) +
                                           " gas sensor channels"};
    }
  }
  return std::nullopt;
}

void RobotLinkHandler::HandleTimeReply(RobotState& robot,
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

void RobotLinkHandler::SendAcks() {
  // One time for the round: the database writes for one robot must not
  // make the next one's ack look early.
  const auto now = deps_.clock->SteadyNow();
  for (auto& [id, r] : *deps_.robots) {
    if (r.session_id == 0) continue;
    // Cumulative acknowledgement of everything processed (alarms
    // committed).
    const auto ack = r.seq.AckDue(
        deps_.alarms->AckLimit(r.view.id, r.boot_id, r.seq.decided()), now,
        Seconds(options_.min_ack_interval_s));
    if (!ack) continue;
    auto s = r.session.lock();
    if (!s) continue;
    // Persisted first. If that fails, no ack this time (retried).
    if (!r.seq.Persisted(*ack)) {
      if (auto st = deps_.store->SaveLastSeq(id, r.boot_id, *ack); !st) {
        // Every round while the disk fails: logged once, when it starts.
        deps_.health->Failed("saving robot " + id +
                             "'s sequence: " + st.error().message);
        continue;
      }
      deps_.health->Worked();
      r.seq.Saved(*ack);
    }
    Send(s, robot_link::EncodeAck(*ack));
    r.seq.Acked(*ack, now);
  }
}

void RobotLinkHandler::SendTimeSyncs() {
  const auto now = deps_.clock->SteadyNow();
  const auto period = Seconds(options_.time_sync_period_s);
  for (auto& [id, r] : *deps_.robots) {
    if (r.session_id == 0 || !r.clock.SyncDue(now, period)) continue;
    if (auto s = r.session.lock()) {
      r.clock.Sent(now);
      Send(s, robot_link::EncodeTimeSync(ToUnixSeconds(deps_.clock->Now())));
    }
  }
}

void RobotLinkHandler::CloseSilentLinks() {
  for (const auto& s : deps_.links->TakeSilent(deps_.clock->SteadyNow())) {
    CANARY_LOG(Info) << "closing robot link from " << s->remote()
                     << ": no hello in time";
    s->Close(websocket::close_code::policy_error, "hello required");
  }
}

}  // namespace canary::server
