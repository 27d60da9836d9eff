#include "server/net/connection_limit.h"

#include <algorithm>

namespace canary::server {

ConnectionLimit::Slot ConnectionLimit::TryAcquire(const std::string& address) {
  {
    MutexLock lock(mutex_);
    int& n = open_by_address_[address];
    const bool busy = 4 * open_ >= 3 * max_total_;
    if (n >= max_per_address_ || open_ >= max_total_ ||
        (busy && n >= std::max(1, max_total_ / 8))) {
      if (n == 0) open_by_address_.erase(address);
      refused_++;
      return nullptr;
    }
    n++;
    open_++;
  }
  // The slot keeps the limit alive, so a session may outlive the listener.
  auto self = shared_from_this();
  // (The pointer only makes the slot non-null; the deleter does the work.)
  return Slot(static_cast<void*>(this),
              [self, address](void*) { self->Release(address); });
}

void ConnectionLimit::Release(const std::string& address) {
  MutexLock lock(mutex_);
  auto it = open_by_address_.find(address);
  if (it == open_by_address_.end()) return;
  open_--;
  if (--it->second <= 0) open_by_address_.erase(it);
}

int ConnectionLimit::open() const {
  MutexLock lock(mutex_);
  return open_;
}

}  // namespace canary::server
