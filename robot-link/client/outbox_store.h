// The robot side's durable state: the outbox of reliable messages the station
// has not acknowledged, the sequence counter and the boot id, in one
// directory, so a restart of the robot's software resends what was pending
// and continues its sequence (the station then drops what it already has).
//
// Files: 'state' (boot id and the highest reserved sequence number, written
// atomically and fsynced), 'outbox.log' (one encoded frame per line, appended
// and optionally fsynced) and 'acked' (the highest acknowledged seq, written
// atomically without fsync: losing it only causes resends, which the station
// drops). Sequence numbers are reserved in blocks, so the counter costs one
// fsync per block, not per message.
#ifndef CANARY_ROBOT_LINK_CLIENT_OUTBOX_STORE_H_
#define CANARY_ROBOT_LINK_CLIENT_OUTBOX_STORE_H_

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "common/result.h"

namespace canary::robot_link {

struct OutboxEntry {
  uint64_t seq = 0;
  bool droppable = false;  // A gas reading: goes first when the outbox is full.
  std::string frame;       // The encoded text frame, as sent.
};

class OutboxStore {
 public:
  // Opens 'dir' (created if missing) and reads what an earlier run left.
  // 'robot_id' must match the one stored there: a directory belongs to one
  // robot. Entries that fail to decode are skipped (counted).
  static Result<OutboxStore> Open(const std::string& dir,
                                  const std::string& robot_id, bool fsync);

  const std::string& boot_id() const { return boot_id_; }
  // The first sequence number this run may use.
  uint64_t first_free_seq() const { return reserved_ + 1; }
  // Unacknowledged entries from the earlier run, in seq order.
  std::vector<OutboxEntry> TakeLoaded() { return std::move(loaded_); }
  std::size_t skipped_on_load() const { return skipped_; }
  std::size_t lines_in_log() const { return lines_in_log_; }

  // Persists that sequence numbers up to 'seq' may be in use (fsync).
  Status Reserve(uint64_t seq);
  // Appends one entry to the log (fsync if asked).
  Status Append(const OutboxEntry& entry);
  // Records the cumulative ack; rewrites the log without the acknowledged
  // entries when they are most of it ('pending' is what is left).
  Status Acked(uint64_t seq, const std::deque<OutboxEntry>& pending);
  // Rewrites the log to hold exactly 'pending' (after drops).
  Status Rewrite(const std::deque<OutboxEntry>& pending);

 private:
  OutboxStore() = default;
  Status WriteState();

  std::string dir_;
  std::string robot_id_;
  bool fsync_ = true;
  std::string boot_id_;
  uint64_t reserved_ = 0;
  uint64_t acked_ = 0;
  std::size_t lines_in_log_ = 0;
  std::vector<OutboxEntry> loaded_;
  std::size_t skipped_ = 0;
};

// A new random boot id ("b" + 16 hex digits).
std::string NewBootId();

}  // namespace canary::robot_link

#endif  // CANARY_ROBOT_LINK_CLIENT_OUTBOX_STORE_H_
