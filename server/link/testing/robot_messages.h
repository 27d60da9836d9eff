// For the link's tests: a robot message as the wire carries it (encoded,
// then decoded as the station decodes it, binary frames as binary), and a
// laser scan of a wall ahead.
#ifndef CANARY_SERVER_LINK_TESTING_ROBOT_MESSAGES_H_
#define CANARY_SERVER_LINK_TESTING_ROBOT_MESSAGES_H_

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>

#include "common/result.h"
#include "common/time.h"
#include "robot-link/protocol/codec.h"
#include "robot-link/protocol/messages.h"

namespace canary::server::testing {

// 'payload' from 'robot' as seq 'seq', stamped 'offset_s' after 'now',
// through the wire format; 'facts' as the decoder read them.
template <class Payload>
Result<robot_link::RobotMessage> AsReceived(const std::string& robot,
                                            uint64_t seq, Payload payload,
                                            Time now, double offset_s,
                                            robot_link::FrameFacts* facts) {
  robot_link::RobotMessage m;
  m.envelope.robot = robot;
  m.envelope.seq = seq;
  m.envelope.stamp = now + std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::duration<double>(offset_s));
  m.payload = std::move(payload);
  const std::string wire = robot_link::Encode(m);
  return robot_link::IsBinary(m.payload) ? robot_link::DecodeBinary(wire, facts)
                                         : robot_link::Decode(wire, facts);
}

// A wall 'range_m' ahead: 21 beams over ±0.2 rad, stamped 'stamp'.
inline robot_link::LaserScanMessage WallScan(double range_m, Time stamp = {}) {
  robot_link::LaserScanMessage m;
  m.sensor_id = "laser";
  m.scan.stamp = stamp;
  m.scan.angle_min_rad = -0.2;
  m.scan.angle_max_rad = 0.2;
  m.scan.angle_increment_rad = 0.02;
  m.scan.range_min_m = 0.1;
  m.scan.range_max_m = 8;
  m.scan.ranges_m.assign(21, static_cast<float>(range_m));
  return m;
}

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_LINK_TESTING_ROBOT_MESSAGES_H_
