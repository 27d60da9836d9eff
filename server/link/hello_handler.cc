#include "server/link/hello_handler.h"

#include <vector>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"
#include "server/link/hello_check.h"

namespace canary::server {

namespace websocket = boost::beast::websocket;

void HelloHandler::Handle(const std::shared_ptr<WebSocketSession>& session,
                          const robot_link::RobotMessage& message,
                          Time received) {
  const auto& env = message.envelope;
  const auto& hello = std::get<robot_link::Hello>(message.payload);
  if (const RobotState* existing = deps_.robots->OfSession(session->id());
      existing != nullptr && existing->view.id != env.robot) {
    return deps_.reject(
        session,
        {"robot_mismatch",
         "this link already belongs to robot '" + existing->view.id + "'"},
        env.seq);
  }
  // Authentication: the token's hash must match the provisioned one.
  auto record = deps_.store->FindRobot(env.robot);
  if (!record) deps_.health->Failed(record.error().message);
  const std::string why = HelloRefusal(env.robot, hello, record);
  if (!why.empty()) {
    (*deps_.auth_failures)++;
    const auto note =
        deps_.links->Refused(session->id(), deps_.clock->SteadyNow());
    // One line per address a minute, however fast a token is guessed.
    if (note.log) {
      CANARY_LOG(Warning) << "robot link from " << session->remote()
                          << " refused: robot '" << env.robot << "': " << why
                          << (note.unlogged_before == 0
                                  ? ""
                                  : " (and " +
                                        std::to_string(note.unlogged_before) +
                                        " more refused from that address "
                                        "since the last such line)");
    }
    // The robot learns only that it failed, not which part was wrong.
    deps_.reject(session,
                 {"auth_failed", "unknown robot id, wrong token or wrong kind"},
                 std::nullopt);
    session->Close(websocket::close_code::policy_error,
                   "authentication failed");
    return;
  }
  RobotState* found = deps_.robots->FindOrAdd(env.robot);
  if (found == nullptr) {
    return deps_.reject(
        session, {"too_many_robots", "the station tracks at most 64 robots"},
        env.seq);
  }
  RobotState& robot = *found;
  // One live session per robot: the newer link wins (a robot that lost its
  // link reconnects before the old TCP connection times out).
  const uint64_t previous = robot.session_id;
  if (auto old = deps_.robots->Bind(robot, session)) {
    old->Close(websocket::close_code::policy_error,
               "replaced by a newer connection");
  }
  if (previous != 0 && previous != session->id()) {
    CANARY_LOG(Info) << "robot " << env.robot
                     << ": new connection replaces session " << previous;
  }
  deps_.links->Welcomed(session->id());
  session->Grant(robot_link::kMaxBinaryFrameBytes,
                 WebSocketLimits{}.max_messages_in_flight);
  if (hello.boot_id != robot.boot_id) StartBoot(robot, hello, **record);
  robot.boot_id = hello.boot_id;
  // A robot whose software restarted with saved state keeps its boot (and
  // sequence) but its odometry may start afresh: no speed check across it.
  robot.last_raw_odometry.reset();
  robot.seq.Welcome(deps_.alarms->AckLimit(robot.view.id, robot.boot_id,
                                           robot.seq.decided()));
  robot.view.kind = hello.kind;
  robot.view.declared_sensors = hello.sensors;
  deps_.sensors->DeclareSensors(env.robot, hello.sensors);
  for (const auto& sensor : hello.sensors) {
    if (!robot_link::IsKnownSensorType(sensor.type)) {
      CANARY_LOG(Warning) << "robot " << env.robot << ": sensor '" << sensor.id
                          << "' is of type '" << sensor.type
                          << "', which this station does not support; its "
                             "data will be refused";
    }
  }
  robot.view.last_seen = received;  // Bind marked it connected and dirty.
  (*deps_.messages_accepted)++;
  storage::RobotRecord seen;
  seen.id = env.robot;
  seen.kind = robot_link::RobotKindName(hello.kind);
  seen.first_seen = seen.last_seen = received;
  if (auto s = deps_.store->UpsertRobot(seen); !s) {
    deps_.health->Failed(s.error().message);
    CANARY_LOG(Error) << "storing robot " << env.robot
                      << " failed: " << s.error().message;
  }
  if (auto s =
          deps_.store->SaveLastSeq(env.robot, robot.boot_id, robot.seq.acked());
      !s) {
    deps_.health->Failed(s.error().message);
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
  deps_.send(session, robot_link::EncodeWelcome({deps_.version, env.robot,
                                                 robot.seq.acked(),
                                                 deps_.clock->Now()}));
  robot.clock.Sent(deps_.clock->SteadyNow());
  deps_.send(session,
             robot_link::EncodeTimeSync(ToUnixSeconds(deps_.clock->Now())));
  deps_.commands->Reconnected(robot.view.id);
}

void HelloHandler::StartBoot(RobotState& robot, const robot_link::Hello& hello,
                             const storage::RobotRecord& stored) {
  const std::string& id = robot.view.id;
  // A boot this station has not seen in this run: continue from what the
  // database remembers of it (a station restart), else from the start.
  robot.seq.ContinueBoot(stored.boot_id == hello.boot_id ? stored.last_seq : 0);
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
    auto loaded = deps_.store->LoadOdometryCorrections(id, hello.boot_id,
                                                       kCorrectionsLoaded);
    if (!loaded) {
      deps_.health->Failed(loaded.error().message);
      // Its past corrections are unknown: its own poses of that past
      // place nothing (§ 3.10 falls to the next rule).
      robot.track.MarkCorrectionsLost();
      CANARY_LOG(Warning) << "robot " << id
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
      CANARY_LOG(Info) << "robot " << id << ": boot " << hello.boot_id
                       << " goes on from its last odometry correction ("
                       << loaded->size() << " on record)";
    }
  } else if (auto pruned =
                 deps_.store->PruneOdometryCorrections(id, hello.boot_id);
             !pruned) {
    // A new boot: the old ones' corrections place nothing any more.
    deps_.health->Failed(pruned.error().message);
  }
  if (deps_.new_boot) deps_.new_boot(id);
  // The new filter's trajectory says nothing of the old boot's readings
  // (and a new clock could put them on it by mistake).
  robot.gas.Forget();
  deps_.site_frame->ForgetRobot(id);  // Poses of a frame now gone.
}

}  // namespace canary::server
