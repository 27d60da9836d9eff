// IoThread and PeriodicTimer on real threads and a real clock (short
// periods; every wait is bounded).
#include "server/app/io_thread.h"

#include <gtest/gtest.h>

#include <boost/asio/post.hpp>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <vector>

namespace canary::server {
namespace {

namespace net = boost::asio;

TEST(IoThreadTest, RunsWorkInOrderOnItsThreadAndGoesOnAfterAThrow) {
  IoThread io("test worker");
  std::vector<int> ran;
  std::thread::id ran_on;
  net::post(io.context(), [&] { ran.push_back(1); });  // Before Start.
  io.Start();
  net::post(io.context(), [] { throw std::runtime_error("bad handler"); });
  net::post(io.context(), [&] {
    ran.push_back(2);
    ran_on = std::this_thread::get_id();
  });
  io.Stop();  // Runs what is queued first.
  EXPECT_FALSE(io.running());
  EXPECT_EQ(ran, (std::vector<int>{1, 2}));
  EXPECT_NE(ran_on, std::this_thread::get_id());
  EXPECT_EQ(io.failures(), 1u);
  io.Stop();  // Idempotent.
}

TEST(IoThreadTest, StopBeforeStartIsANoOp) {
  IoThread io("never started");
  io.Stop();
  EXPECT_FALSE(io.running());
}

TEST(PeriodicTimerTest, RunsUntilCancelledEvenWhenItsWorkThrows) {
  IoThread io("timer thread");
  std::mutex mutex;
  std::condition_variable cv;
  int runs = 0;
  PeriodicTimer timer(io.context(), std::chrono::milliseconds(5), [&] {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++runs;
    }
    cv.notify_all();
    throw std::runtime_error("tick failed");
  });
  timer.Start();
  io.Start();
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(
        cv.wait_for(lock, std::chrono::seconds(10), [&] { return runs >= 3; }));
  }
  timer.Cancel();  // From another thread.
  int at_cancel;
  {
    std::lock_guard<std::mutex> lock(mutex);
    at_cancel = runs;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  io.Stop();  // Returns: nothing is armed any more.
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_LE(runs, at_cancel + 1);  // At most the one under way.
  EXPECT_GE(io.failures(), 3u);
}

// Cancelled from another thread, a timer with a long period does not keep
// its io thread waiting out the period: Stop returns at once.
TEST(PeriodicTimerTest, ACancelFromAnotherThreadLetsTheThreadStop) {
  IoThread io("timer thread");
  int runs = 0;
  PeriodicTimer timer(io.context(), std::chrono::minutes(10), [&] { ++runs; });
  timer.Start();
  io.Start();
  std::thread other([&] { timer.Cancel(); });
  other.join();
  const auto before = std::chrono::steady_clock::now();
  io.Stop();
  // Without the cancel on its own thread Stop would wait ten minutes.
  EXPECT_LT(std::chrono::steady_clock::now() - before, std::chrono::minutes(1));
  EXPECT_EQ(runs, 0);
}

}  // namespace
}  // namespace canary::server
