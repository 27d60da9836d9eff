// One robot's sequence numbers on its link (docs/robot-link.md § 3.7):
// the highest seq the station decided (accepted or refused: the ack covers
// both, so a robot never resends a message the station refuses), the
// highest acknowledged on the current link and the highest persisted (what
// is acknowledged must be on disk first, so a restarted station never takes
// it again). A plain value, owned by the pipeline thread.
#ifndef CANARY_SERVER_LINK_LINK_SEQUENCE_H_
#define CANARY_SERVER_LINK_LINK_SEQUENCE_H_

#include <chrono>
#include <cstdint>
#include <optional>

namespace canary::server {

class LinkSequence {
 public:
  using SteadyTime = std::chrono::steady_clock::time_point;

  // A boot this station has not seen in this run: it continues after
  // 'stored', the seq the database kept for it (0 for a boot never seen).
  void ContinueBoot(uint64_t stored) {
    decided_ = stored;
    saved_ = stored;
  }

  // Whether 'seq' is new; then it is decided. A resend of a decided one is
  // not (a reconnect resends what was not acknowledged), and the ack goes
  // out again at the next flush so the robot can let it go.
  bool Decide(uint64_t seq) {
    if (seq <= decided_) {
      acked_ = 0;
      return false;
    }
    decided_ = seq;
    return true;
  }
  uint64_t decided() const { return decided_; }

  // The welcome of a new link acknowledges 'acked' (at most decided(): the
  // caller holds it short of an alarm not yet stored).
  void Welcome(uint64_t acked) { acked_ = acked; }
  uint64_t acked() const { return acked_; }

  // The cumulative ack to send at 'now' for messages done up to 'ackable':
  // none when it says nothing new, or when the last went out less than
  // 'min_interval' ago (at most one per interval, § 3.7).
  std::optional<uint64_t> AckDue(uint64_t ackable, SteadyTime now,
                                 std::chrono::nanoseconds min_interval) const {
    if (ackable <= acked_ || now - last_ack_sent_ < min_interval)
      return std::nullopt;
    return ackable;
  }
  // Whether 'seq' is on disk already (then it may be acknowledged now).
  bool Persisted(uint64_t seq) const { return seq <= saved_; }
  void Saved(uint64_t seq) { saved_ = seq; }
  void Acked(uint64_t seq, SteadyTime now) {
    acked_ = seq;
    last_ack_sent_ = now;
  }

 private:
  uint64_t decided_ = 0;
  uint64_t acked_ = 0;
  uint64_t saved_ = 0;
  SteadyTime last_ack_sent_{};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_LINK_SEQUENCE_H_
