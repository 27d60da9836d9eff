#include "server/workers/worker_thread.h"

#include <gtest/gtest.h>

#include <chrono>
#include <deque>
#include <stdexcept>
#include <vector>

namespace canary::server {
namespace {

using namespace std::chrono_literals;

// An owner as the workers are: a queue under the worker's lock.
class Queue {
 public:
  explicit Queue(WorkerThreadOptions options = {})
      : worker_(std::move(options)) {}
  ~Queue() { worker_.Stop(); }

  void Start(std::function<void(int)> run,
             WorkerThread::After after = nullptr) {
    run_ = std::move(run);
    worker_.Start(
        [this]() CANARY_REQUIRES(worker_.mutex()) { return !items_.empty(); },
        [this]() CANARY_REQUIRES(worker_.mutex()) -> std::function<void()> {
          const int item = items_.front();
          items_.pop_front();
          return [this, item] { run_(item); };
        },
        std::move(after));
  }
  void Push(int item) {
    {
      MutexLock lock(worker_.mutex());
      items_.push_back(item);
    }
    worker_.Notify();
  }
  std::size_t waiting() const {
    MutexLock lock(worker_.mutex());
    return items_.size();
  }
  WorkerThread& worker() { return worker_; }

 private:
  std::deque<int> items_ CANARY_GUARDED_BY(worker_.mutex());
  std::function<void(int)> run_;
  WorkerThread worker_;
};

// Waits up to 5 s for 'done'.
template <typename F>
bool Eventually(F done) {
  for (int i = 0; i < 500 && !done(); ++i) std::this_thread::sleep_for(10ms);
  return done();
}

TEST(WorkerThreadTest, RunsWorkInTheOrderTheOwnerGivesIt) {
  Queue queue;
  std::mutex seen_mutex;
  std::vector<int> seen;
  queue.Start([&](int item) {
    std::lock_guard lock(seen_mutex);
    seen.push_back(item);
  });
  for (int i = 0; i < 100; ++i) queue.Push(i);
  ASSERT_TRUE(
      Eventually([&] { return queue.worker().counters().runs == 100; }));
  std::lock_guard lock(seen_mutex);
  ASSERT_EQ(seen.size(), 100u);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(seen[i], i);
}

TEST(WorkerThreadTest, WorkThatThrowsIsCountedAndTheThreadGoesOn) {
  Queue queue({.name = "test"});
  std::atomic<int> ran{0};
  queue.Start([&](int item) {
    if (item % 2) throw std::runtime_error("odd");
    ran++;
  });
  for (int i = 0; i < 10; ++i) queue.Push(i);
  ASSERT_TRUE(Eventually([&] { return queue.worker().counters().runs == 10; }));
  EXPECT_EQ(ran, 5);
  EXPECT_EQ(queue.worker().counters().failures, 5u);
}

TEST(WorkerThreadTest, StopFinishesTheWorkUnderWayAndDropsWhatWaits) {
  Queue queue;
  std::atomic<bool> started{false}, finished{false};
  std::atomic<int> ran{0};
  queue.Start([&](int item) {
    if (item == 0) {
      started = true;
      // Long work ends early when asked to stop, as a map build does.
      while (!queue.worker().stopping()) std::this_thread::sleep_for(1ms);
      finished = true;
    }
    ran++;
  });
  queue.Push(0);
  ASSERT_TRUE(Eventually([&] { return started.load(); }));
  for (int i = 1; i <= 5; ++i) queue.Push(i);
  bool dropped = false;
  queue.worker().Stop([&] { dropped = true; });
  EXPECT_TRUE(dropped);
  EXPECT_TRUE(finished);
  EXPECT_EQ(ran, 1);  // The five waiting never ran.
  EXPECT_EQ(queue.waiting(), 5u);
  // Work queued after the stop never runs either; a second stop is harmless.
  queue.Push(6);
  queue.worker().Stop();
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(ran, 1);
}

TEST(WorkerThreadTest, APeriodWakesTheThreadForItsHousekeeping) {
  Queue queue({.name = "periodic", .period = 10ms});
  std::atomic<int> afters{0};
  queue.Start([](int) {}, [&] { afters++; });
  // No work at all: 'after' still runs, about every 10 ms.
  ASSERT_TRUE(Eventually([&] { return afters >= 5; }));
  EXPECT_EQ(queue.worker().counters().runs, 0u);
}

TEST(WorkerThreadTest, WithoutAPeriodItSleepsUntilNotified) {
  Queue queue;
  std::atomic<int> afters{0};
  queue.Start([](int) {}, [&] { afters++; });
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(afters, 0);
  queue.Push(1);
  ASSERT_TRUE(Eventually([&] { return afters == 1; }));
  EXPECT_EQ(queue.worker().counters().runs, 1u);
}

}  // namespace
}  // namespace canary::server
