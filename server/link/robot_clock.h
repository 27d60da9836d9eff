// How one robot's clock relates to the station's (docs/robot-link.md
// § 3.6): time_sync requests at their period, the replies that count, and
// robot stamps turned into station time. A plain value, owned by the
// pipeline thread; all times are passed in.
#ifndef CANARY_SERVER_LINK_ROBOT_CLOCK_H_
#define CANARY_SERVER_LINK_ROBOT_CLOCK_H_

#include <chrono>
#include <optional>

#include "common/time.h"
#include "robot-link/protocol/clock_offset.h"
#include "robot-link/protocol/messages.h"

namespace canary::server {

class RobotClock {
 public:
  using SteadyTime = std::chrono::steady_clock::time_point;

  // A new boot may bring a new clock: what was learnt goes.
  void Reset() { estimator_ = robot_link::ClockOffsetEstimator(); }

  // Whether a time_sync is due at 'now' (one per 'period' per link); Sent
  // records one.
  bool SyncDue(SteadyTime now, std::chrono::nanoseconds period) const {
    return now - last_sync_ >= period;
  }
  void Sent(SteadyTime now) { last_sync_ = now; }

  // A time_reply that arrived at station time 'received'. Only answers to
  // the station's own requests of the last 30 s count (a reply naming a
  // future or an old request is ignored). Whether it counted.
  bool AddReply(const robot_link::TimeReply& reply, Time received) {
    const double t4 = ToUnixSeconds(received);
    if (reply.t1_s > t4 || t4 - reply.t1_s > kMaxReplyAge_s) return false;
    estimator_.AddExchange(reply.t1_s, reply.t2_s, reply.t3_s, t4);
    return true;
  }
  bool has_estimate() const { return estimator_.has_estimate(); }

  // Robot stamp to station time, by the estimated offset; the robot's own
  // stamp while there is no estimate, or when the estimate gives a time
  // before 1970 or after 2100 (a wild clock must not date an alarm there).
  Time ToStation(Time robot_stamp) const {
    const auto station_s = estimator_.ToStation(ToUnixSeconds(robot_stamp));
    if (!station_s || !(*station_s > 0) || *station_s > kLatestStation_s)
      return robot_stamp;
    return FromUnixSeconds(*station_s);
  }

  // Station minus robot clock at station time 't' (s), for the view.
  std::optional<double> OffsetAt(Time t) const {
    return estimator_.OffsetAt(ToUnixSeconds(t));
  }
  double rate() const { return estimator_.rate(); }
  std::optional<double> rtt_s() const { return estimator_.rtt_s(); }

 private:
  static constexpr double kMaxReplyAge_s = 30;
  static constexpr double kLatestStation_s = 4102444800.0;  // 2100-01-01.

  robot_link::ClockOffsetEstimator estimator_;
  SteadyTime last_sync_{};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_ROBOT_CLOCK_H_
