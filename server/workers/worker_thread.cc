#include "server/workers/worker_thread.h"

#include <exception>
#include <utility>

#include "common/logging.h"

namespace canary::server {

WorkerThread::WorkerThread(WorkerThreadOptions options)
    : options_(std::move(options)) {}

WorkerThread::~WorkerThread() { Stop(); }

void WorkerThread::Start(Ready ready, Take take, After after) {
  if (thread_.joinable() || stopping_) return;
  ready_ = std::move(ready);
  take_ = std::move(take);
  after_ = std::move(after);
  thread_ = std::thread([this] { Run(); });
}

void WorkerThread::Stop(const std::function<void()>& drop) {
  {
    MutexLock lock(mutex_);
    stopping_ = true;
    if (drop) drop();
  }
  wake_.notify_all();
  if (thread_.joinable() && thread_.get_id() != std::this_thread::get_id()) {
    thread_.join();
  }
}

void WorkerThread::Run() {
  // Called with mutex_ held (the condition variable's predicate).
  const auto wakes = [this]() CANARY_REQUIRES(mutex_) {
    return stopping_.load() || ready_();
  };
  while (true) {
    std::function<void()> work;
    {
      MutexLock lock(mutex_);
      if (options_.period.count() > 0) {
        lock.WaitFor(wake_, options_.period, wakes);
      } else {
        lock.Wait(wake_, wakes);
      }
      if (stopping_) return;
      if (ready_()) work = take_();
    }
    if (work) {
      RunCaught(work);
      counters_.runs++;
    }
    if (after_) RunCaught(after_);
  }
}

void WorkerThread::RunCaught(const std::function<void()>& work) {
  try {
    work();
  } catch (const std::exception& e) {
    counters_.failures++;
    CANARY_LOG(Error) << options_.name << ": work failed: " << e.what();
  } catch (...) {
    counters_.failures++;
    CANARY_LOG(Error) << options_.name << ": work failed";
  }
}

}  // namespace canary::server
