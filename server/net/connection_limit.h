// Open HTTP connections per peer address, so one host (a scanner, a runaway
// script, a broken robot reconnecting in a loop) cannot take every socket
// and thread of the station from the others, and in all, so that the
// station never runs out of file descriptors: once three quarters of
// max_total are open, an address already holding an eighth of it is
// refused, which keeps the last quarter for everybody else (an operator
// checking /api/health while a host holds connections half open).
#ifndef CANARY_SERVER_NET_CONNECTION_LIMIT_H_
#define CANARY_SERVER_NET_CONNECTION_LIMIT_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>

#include "common/mutex.h"
#include "common/thread_annotations.h"

namespace canary::server {

class ConnectionLimit : public std::enable_shared_from_this<ConnectionLimit> {
 public:
  // A slot: the connection counts against its address until it is released.
  using Slot = std::shared_ptr<void>;

  ConnectionLimit(int max_per_address, int max_total)
      : max_per_address_(max_per_address), max_total_(max_total) {}

  // A slot for one more connection from 'address', or null when that address
  // already holds max_per_address, or the station max_total, or its share
  // of them while the station is busy (counted as refused). Thread-safe,
  // O(1).
  Slot TryAcquire(const std::string& address);

  int max_per_address() const { return max_per_address_; }
  int max_total() const { return max_total_; }
  uint64_t refused() const { return refused_.load(); }
  // Connections open now, from all addresses.
  int open() const;

 private:
  void Release(const std::string& address);

  const int max_per_address_;
  const int max_total_;
  mutable Mutex mutex_;
  std::unordered_map<std::string, int> open_by_address_
      CANARY_GUARDED_BY(mutex_);
  int open_ CANARY_GUARDED_BY(mutex_) = 0;
  std::atomic<uint64_t> refused_{0};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_CONNECTION_LIMIT_H_
