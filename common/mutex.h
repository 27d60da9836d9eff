#ifndef CANARY_COMMON_MUTEX_H_
#define CANARY_COMMON_MUTEX_H_

// std::mutex with the annotations clang's thread-safety analysis reads
// (libstdc++'s has none), and its scoped lock.

#include <condition_variable>
#include <mutex>
#include <shared_mutex>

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

// std::shared_mutex, annotated: writers hold it alone (WriterLock), readers
// together (ReaderLock).
class CANARY_CAPABILITY("shared mutex") SharedMutex {
 public:
  void Lock() CANARY_ACQUIRE() { mutex_.lock(); }
  void Unlock() CANARY_RELEASE() { mutex_.unlock(); }
  void LockShared() CANARY_ACQUIRE_SHARED() { mutex_.lock_shared(); }
  void UnlockShared() CANARY_RELEASE_SHARED() { mutex_.unlock_shared(); }

 private:
  std::shared_mutex mutex_;
};

class CANARY_SCOPED_CAPABILITY WriterLock {
 public:
  explicit WriterLock(SharedMutex& mutex) CANARY_ACQUIRE(mutex)
      : mutex_(mutex) {
    mutex_.Lock();
  }
  ~WriterLock() CANARY_RELEASE() { mutex_.Unlock(); }
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;

 private:
  SharedMutex& mutex_;
};

class CANARY_SCOPED_CAPABILITY ReaderLock {
 public:
  explicit ReaderLock(SharedMutex& mutex) CANARY_ACQUIRE_SHARED(mutex)
      : mutex_(mutex) {
    mutex_.LockShared();
  }
  ~ReaderLock() CANARY_RELEASE() { mutex_.UnlockShared(); }
  ReaderLock(const ReaderLock&) = delete;
  ReaderLock& operator=(const ReaderLock&) = delete;

 private:
  SharedMutex& mutex_;
};

}  // namespace canary

#endif  // CANARY_COMMON_MUTEX_H_
