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
    std::lock_guard lock(mutex_);
    stopping_ = true;
    if (drop) drop();
  }
  wake_.notify_all();
  if (thread_.joinable() && thread_.get_id() != std::this_thread::get_id()) {
    thread_.join();
  }
}

void WorkerThread::Run() {
  const auto wakes = [this] { return stopping_.load() || ready_(); };
  while (true) {
    std::function<void()> work;
    {
      std::unique_lock lock(mutex_);
      if (options_.period.count() > 0) {
        wake_.wait_for(lock, options_.period, wakes);
      } else {
        wake_.wait(lock, wakes);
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
