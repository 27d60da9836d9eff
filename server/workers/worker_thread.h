#ifndef CANARY_SERVER_WORKERS_WORKER_THREAD_H_
#define CANARY_SERVER_WORKERS_WORKER_THREAD_H_

// One background thread for a service whose work must not run on the
// pipeline (SLAM, planning): the thread, its lock, its waking, its stop and
// the catching of what its work throws are written here once. What work
// waits and which runs next (round robin over robots, the newest map
// replacing a waiting one, a bounded queue) stays the owner's: it keeps its
// queues GUARDED_BY(worker_.mutex()) and answers Ready() and Take() from
// them.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "common/mutex.h"

namespace canary::server {

struct WorkerThreadOptions {
  // In the log: "<name>: work failed: ...".
  std::string name = "worker";
  // The thread also wakes this often with nothing to do, for the owner's
  // periodic work (Start's 'after'); zero: only when notified.
  std::chrono::milliseconds period{0};
};

struct WorkerThreadCounters {
  std::atomic<uint64_t> runs{0};      // Work taken and run.
  std::atomic<uint64_t> failures{0};  // Of those, or of 'after', that threw.
};

class WorkerThread {
 public:
  // Called on the worker with mutex() held: whether work waits. Cheap.
  using Ready = std::function<bool()>;
  // Called on the worker with mutex() held when Ready(): the next work, which
  // runs without the lock (an empty function: nothing after all).
  using Take = std::function<std::function<void()>()>;
  // Called on the worker without the lock after every wake, work or not.
  using After = std::function<void()>;

  explicit WorkerThread(WorkerThreadOptions options);
  // Stops and joins, if the owner has not (it should: its Ready and Take
  // read members that go before this one's destructor runs).
  ~WorkerThread();
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  // Starts the thread; once, from the owner's constructor when everything
  // the functions read is built.
  void Start(Ready ready, Take take, After after = nullptr);

  // The lock that guards the owner's queues (MutexLock it; Ready, Take and
  // Stop's 'drop' run with it held).
  Mutex& mutex() const CANARY_RETURN_CAPABILITY(mutex_) { return mutex_; }
  // Wakes the worker: call after queueing work (with or without the lock).
  void Notify() { wake_.notify_one(); }

  // Any thread but the worker's. Sets stopping, runs 'drop' under the lock
  // (the owner clears its queues there: waiting work never runs), wakes the
  // worker and joins it; the work under way finishes first (long work polls
  // stopping() to end early). Idempotent.
  void Stop(const std::function<void()>& drop = nullptr);
  // Any thread, without the lock: for cancel callbacks of long work.
  bool stopping() const { return stopping_.load(); }

  const WorkerThreadCounters& counters() const { return counters_; }

 private:
  void Run();
  // Runs 'work', logging and counting what it throws.
  void RunCaught(const std::function<void()>& work);

  const WorkerThreadOptions options_;
  mutable Mutex mutex_;
  std::condition_variable wake_;
  Ready ready_;
  Take take_;
  After after_;
  // Written under mutex_ (so a waiting worker cannot miss it), read anywhere.
  std::atomic<bool> stopping_{false};
  WorkerThreadCounters counters_;
  std::thread thread_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_WORKERS_WORKER_THREAD_H_
