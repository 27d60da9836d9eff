#ifndef CANARY_COMMON_MUTEX_H_
#define CANARY_COMMON_MUTEX_H_

// std::mutex with the annotations clang's thread-safety analysis reads
// (libstdc++'s has none), and its scoped lock.

#include <condition_variable>
#include <mutex>

#include "common/thread_annotations.h"

namespace canary {

class CANARY_CAPABILITY("mutex") Mutex {
 public:
  void Lock() CANARY_ACQUIRE() { mutex_.lock(); }
  void Unlock() CANARY_RELEASE() { mutex_.unlock(); }

 private:
  friend class MutexLock;
  std::mutex mutex_;
};

// Holds 'mutex' for its scope. Wait() is a condition variable's wait on it
// (the lock is given up while waiting and held again on return).
class CANARY_SCOPED_CAPABILITY MutexLock {
 public:
  explicit MutexLock(Mutex& mutex) CANARY_ACQUIRE(mutex)
      : lock_(mutex.mutex_) {}
  ~MutexLock() CANARY_RELEASE() {}
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

  template <typename Predicate>
  void Wait(std::condition_variable& cv, Predicate ready) {
    cv.wait(lock_, ready);
  }
  template <typename Duration, typename Predicate>
  void WaitFor(std::condition_variable& cv, Duration timeout, Predicate ready) {
    cv.wait_for(lock_, timeout, ready);
  }

 private:
  std::unique_lock<std::mutex> lock_;
};

}  // namespace canary

#endif  // CANARY_COMMON_MUTEX_H_
