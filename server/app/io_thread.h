// A thread that runs an io_context's handlers one at a time (the station's
// pipeline, its accounts worker), and a timer that runs work periodically
// on one. Written once so that the catching of what a handler throws (log
// it, go on: one bad handler must not take the station down) and the
// shutdown order are the same everywhere.
#ifndef CANARY_SERVER_APP_IO_THREAD_H_
#define CANARY_SERVER_APP_IO_THREAD_H_

#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

namespace canary::server {

class IoThread {
 public:
  // 'name' in the log: "<name> failed: ...".
  explicit IoThread(std::string name);
  // Stops, if the owner has not.
  ~IoThread();
  IoThread(const IoThread&) = delete;
  IoThread& operator=(const IoThread&) = delete;

  // Where to post work and make timers; handlers posted before Start run
  // once it starts.
  boost::asio::io_context& context() { return io_; }
  // Starts the thread; once.
  void Start();
  // Any thread but its own: runs what is queued (and what that queues),
  // then joins. Idempotent; a no-op before Start.
  void Stop();
  bool running() const { return thread_.joinable(); }
  // Handlers that threw (each logged; the thread went on).
  uint64_t failures() const { return failures_.load(); }

 private:
  const std::string name_;
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type>
      guard_;
  std::thread thread_;
  std::atomic<uint64_t> failures_{0};
};

// Runs 'work' every 'period' on the io_context's thread from Start until
// Cancel. The timer is re-armed before the work runs, so work that throws
// (caught by IoThread) does not stop it.
class PeriodicTimer {
 public:
  PeriodicTimer(boost::asio::io_context& io, std::chrono::milliseconds period,
                std::function<void()> work);
  // The io_context's thread, or before it runs.
  void Start();
  // Any thread. The work runs at most once more, on the io thread (a
  // wait that had just ended); the timer itself is cancelled on its
  // thread, so an io thread with nothing else to do can stop at once.
  void Cancel();

 private:
  void Arm();

  boost::asio::io_context& io_;
  const std::chrono::milliseconds period_;
  const std::function<void()> work_;
  boost::asio::steady_timer timer_;
  std::atomic<bool> cancelled_{false};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_IO_THREAD_H_
