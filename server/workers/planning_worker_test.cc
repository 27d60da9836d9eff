#include "server/workers/planning_worker.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "mapping/testing/synthetic_world.h"

namespace canary::server {
namespace {

using mapping::testing::ScannedHall;

// Collects the worker's maps as they are built.
struct Maps {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<PlanningWorker::Map> built;
  PlanningWorker::Map WaitFor(std::size_t n) {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait_for(lock, std::chrono::seconds(30),
                [&] { return built.size() >= n; });
    return built.size() >= n ? built[n - 1] : nullptr;
  }
};

TEST(PlanningWorkerTest, BuildsMapsAndFlagsAnObstacleThatMoved) {
  Maps maps;
  PlanningWorker worker({}, [&](const PlanningWorker::Map& m) {
    std::lock_guard<std::mutex> lock(maps.mutex);
    maps.built.push_back(m);
    maps.cv.notify_all();
  });
  worker.SubmitMap(ScannedHall(std::pair{4.0, 2.7}), 1);
  const auto first = maps.WaitFor(1);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->version, 1u);
  EXPECT_TRUE(first->changes.empty());
  EXPECT_GE(first->objects.size(), 2u);  // The walls, the crate.
  // The crate was pushed 1.5 m east: the walls stay, the crate moved.
  worker.SubmitMap(ScannedHall(std::pair{5.5, 2.7}), 2);
  const auto second = maps.WaitFor(2);
  ASSERT_TRUE(second);
  ASSERT_EQ(second->changes.size(), second->objects.size());
  int moved_or_new = 0, moved_near_crate = 0;
  for (std::size_t i = 0; i < second->objects.size(); ++i) {
    const auto& c = second->changes[i];
    if (c.kind == mapping::ObjectChange::Kind::kStatic) continue;
    ++moved_or_new;
    const auto& s = second->objects[i].shape;
    if (std::abs(s.centre_x_m - 5.8) < 0.5 &&
        std::abs(s.centre_y_m - 3.0) < 0.5)
      ++moved_near_crate;
  }
  EXPECT_EQ(moved_or_new, 1);
  EXPECT_EQ(moved_near_crate, 1);
  // Jobs run against the newest map.
  std::mutex m;
  std::condition_variable cv;
  uint64_t seen = 0;
  ASSERT_TRUE(worker.Post([&](const PlanningWorker::Map& map) {
    std::lock_guard<std::mutex> lock(m);
    seen = map ? map->version : 999;
    cv.notify_all();
  }));
  std::unique_lock<std::mutex> lock(m);
  cv.wait_for(lock, std::chrono::seconds(10), [&] { return seen != 0; });
  EXPECT_EQ(seen, 2u);
  EXPECT_EQ(worker.counters().maps_built.load(), 2u);
}

// The site map changes with every scan; the planner gets a copy of it at
// most every rebuild_period_s, and only of a version it has not had.
TEST(PlanningWorkerTest, AChangingMapIsHandedOverAtMostEveryPeriod) {
  Maps maps;
  MissionOptions options;
  options.rebuild_period_s = 3;
  PlanningWorker worker(options, [&](const PlanningWorker::Map& m) {
    std::lock_guard<std::mutex> lock(maps.mutex);
    maps.built.push_back(m);
    maps.cv.notify_all();
  });
  const auto grid = ScannedHall(std::pair{4.0, 2.7});
  const auto t0 =
      std::chrono::steady_clock::time_point{} + std::chrono::hours(1);
  using std::chrono::milliseconds;
  EXPECT_FALSE(worker.OfferMap(grid, 0, t0));  // Nothing mapped yet.
  EXPECT_TRUE(worker.OfferMap(grid, 1, t0));   // The first at once.
  EXPECT_FALSE(worker.OfferMap(grid, 1, t0 + milliseconds(5000)));
  EXPECT_FALSE(worker.OfferMap(grid, 2, t0 + milliseconds(2900)));
  EXPECT_FALSE(worker.OfferMap(grid, 3, t0 + milliseconds(2999)));
  EXPECT_TRUE(worker.OfferMap(grid, 3, t0 + milliseconds(3000)));
  EXPECT_FALSE(worker.OfferMap(grid, 3, t0 + milliseconds(9000)));
  EXPECT_TRUE(worker.OfferMap(grid, 4, t0 + milliseconds(9000)));
  // What was handed over is built, the newest last; a map still waiting
  // when a newer one came is replaced (a loaded machine: 1 or 3 may go).
  {
    // Until the handler has seen version 4 (latest() is set just before
    // it is called).
    std::unique_lock<std::mutex> wait(maps.mutex);
    maps.cv.wait_for(wait, std::chrono::seconds(30), [&] {
      return !maps.built.empty() && maps.built.back() &&
             maps.built.back()->version == 4;
    });
  }
  ASSERT_TRUE(worker.latest());
  EXPECT_EQ(worker.latest()->version, 4u);
  std::lock_guard<std::mutex> lock(maps.mutex);
  ASSERT_FALSE(maps.built.empty());
  EXPECT_LE(maps.built.size(), 3u);
  uint64_t last = 0;
  for (const auto& m : maps.built) {
    ASSERT_TRUE(m);
    EXPECT_TRUE(m->version == 1 || m->version == 3 || m->version == 4)
        << m->version;
    EXPECT_GT(m->version, last);
    last = m->version;
  }
}

TEST(PlanningWorkerTest, AFullQueueRefusesJobsAndStopDropsThem) {
  MissionOptions options;
  options.max_queued_jobs = 2;
  PlanningWorker worker(options, {});
  std::mutex gate;
  std::unique_lock<std::mutex> hold(gate);  // The first job waits on it.
  int ran = 0;
  ASSERT_TRUE(worker.Post([&](const PlanningWorker::Map&) {
    std::lock_guard<std::mutex> wait(gate);
    ++ran;
  }));
  // While the first runs (blocked), two wait; the third is refused.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(worker.Post([&](const PlanningWorker::Map&) { ++ran; }));
  EXPECT_TRUE(worker.Post([&](const PlanningWorker::Map&) { ++ran; }));
  EXPECT_FALSE(worker.Post([&](const PlanningWorker::Map&) { ++ran; }));
  EXPECT_EQ(worker.counters().jobs_refused.load(), 1u);
  hold.unlock();
  worker.Stop();
  EXPECT_GE(ran, 1);
  EXPECT_LE(ran, 3);
  EXPECT_FALSE(worker.Post([&](const PlanningWorker::Map&) { ++ran; }));
}

}  // namespace
}  // namespace canary::server
