#include "server/app/slam_worker.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <future>
#include <mutex>
#include <vector>

#include "mapping/testing/synthetic_world.h"

namespace canary::server {
namespace {

using mapping::Pose2D;

// A 12 x 8 m room with a pillar, and a drive around the pillar.
struct Drive {
  std::vector<mapping::testing::Segment> world = {
      {0, 0, 12, 0}, {12, 0, 12, 8}, {12, 8, 0, 8}, {0, 8, 0, 0},
      {5, 3, 7, 3},  {7, 3, 7, 5},   {7, 5, 5, 5},  {5, 5, 5, 3}};
  std::vector<Pose2D> poses;
  Drive() {
    for (int i = 0; i < 40; ++i) poses.push_back({2.0 + 0.2 * i, 1.5, 0.0});
    for (int i = 0; i < 20; ++i)
      poses.push_back({10.0, 1.5 + 0.25 * i, M_PI / 2});
  }
  mapping::LaserScan Scan(std::size_t i) const {
    mapping::testing::ScanSpec spec;
    spec.beams = 181;
    spec.fov_rad = M_PI;
    spec.max_range_m = 20;
    spec.noise_m = 0.01;
    return mapping::testing::CastScan(world, poses[i], spec,
                                      static_cast<uint32_t>(i + 1));
  }
};

SlamWorkerOptions SmallFilter() {
  SlamWorkerOptions options;
  options.slam.particles = 5;
  options.slam.seed = 3;
  options.map_period_s = 0;  // A patch with every update.
  options.max_queued_scans = 1000;
  return options;
}

// Collects what the worker hands back, across threads.
struct Updates {
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<SlamUpdate> got;
  void Add(SlamUpdate u) {
    std::lock_guard lock(mutex);
    got.push_back(std::move(u));
    changed.notify_all();
  }
  bool WaitFor(std::size_t n) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, std::chrono::seconds(30),
                            [&] { return got.size() >= n; });
  }
};

// The worker runs the same filter as RbpfSlam run in place: the same
// trajectory, and its patches rebuild exactly the same map on the other
// thread. Odometry is drawn off by a constant offset: the corrections undo it.
TEST(SlamWorkerTest, UpdatesRebuildTheFiltersMapAndTrajectory) {
  const Drive drive;
  const SlamWorkerOptions options = SmallFilter();
  mapping::RbpfSlam reference(options.slam);
  const Pose2D offset{1.0, -2.0, 0.3};  // Odometry frame vs site frame.
  std::vector<Pose2D> odometry;
  for (const Pose2D& p : drive.poses)
    odometry.push_back(mapping::Compose(offset, p));

  Updates updates;
  SlamWorker worker(options, [&](SlamUpdate u) { updates.Add(std::move(u)); });
  std::size_t processed = 0;
  for (std::size_t i = 0; i < drive.poses.size(); ++i) {
    const auto before = reference.stats().processed;
    ASSERT_TRUE(reference.AddScan(drive.Scan(i), odometry[i], i * 0.2));
    processed += reference.stats().processed - before;
    worker.Submit("ugv1", drive.Scan(i), odometry[i], i * 0.2);
  }
  ASSERT_TRUE(updates.WaitFor(processed));
  EXPECT_EQ(worker.counters().updates, processed);
  EXPECT_EQ(worker.counters().scans_submitted, drive.poses.size());
  EXPECT_EQ(worker.counters().scans_skipped + processed, drive.poses.size());
  EXPECT_EQ(worker.counters().scans_dropped, 0u);

  mapping::OccupancyGrid receiver(options.slam.grid);
  for (SlamUpdate& u : updates.got) {
    EXPECT_EQ(u.robot, "ugv1");
    ASSERT_TRUE(u.map_patch.has_value());
    ASSERT_TRUE(receiver.ApplyPatch(std::move(*u.map_patch), u.map_removed));
  }
  const SlamUpdate& last = updates.got.back();
  ASSERT_EQ(last.trajectory.size(), reference.BestTrajectory().size());
  for (std::size_t i = 0; i < last.trajectory.size(); ++i) {
    EXPECT_DOUBLE_EQ(last.trajectory[i].pose.x_m,
                     reference.BestTrajectory()[i].pose.x_m);
    EXPECT_DOUBLE_EQ(last.trajectory[i].pose.y_m,
                     reference.BestTrajectory()[i].pose.y_m);
  }
  EXPECT_EQ(receiver.AllTiles(), reference.BestMap().AllTiles());
  for (const auto& t : reference.BestMap().AllTiles())
    EXPECT_EQ(receiver.TileBytes(t), reference.BestMap().TileBytes(t));
  // The correction maps the odometry pose of the last processed scan onto
  // the filter's pose.
  const Pose2D corrected =
      mapping::Compose(last.map_from_odometry, odometry.back());
  EXPECT_NEAR(corrected.x_m, last.pose_in_map.x_m, 1e-9);
  EXPECT_NEAR(corrected.y_m, last.pose_in_map.y_m, 1e-9);
  EXPECT_EQ(last.particles, 5);
  EXPECT_EQ(last.stats.processed, processed);
}

// Scans the filter would skip are not queued; while the filter is busy a
// full queue drops its oldest scans; a reset starts a new filter.
TEST(SlamWorkerTest, CloseScansAreSkippedAndAFullQueueDropsTheOldest) {
  const Drive drive;
  SlamWorkerOptions options = SmallFilter();
  options.max_queued_scans = 2;
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  Updates updates;
  SlamWorker worker(options, [&](SlamUpdate u) {
    const bool first = u.stats.processed == 1;
    updates.Add(std::move(u));
    if (first) released.wait();  // Holds the worker inside the first update.
  });
  // The same pose ten times: one scan to process, nine skipped.
  for (int i = 0; i < 10; ++i)
    worker.Submit("ugv1", drive.Scan(0), drive.poses[0], i * 0.1);
  ASSERT_TRUE(updates.WaitFor(1));
  EXPECT_EQ(worker.counters().scans_skipped, 9u);
  // Five scans 0.6 m apart while the worker waits: two fit, three drop.
  for (std::size_t i = 3; i <= 15; i += 3)
    worker.Submit("ugv1", drive.Scan(i), drive.poses[i], i * 0.2);
  EXPECT_EQ(worker.counters().scans_dropped, 3u);
  EXPECT_EQ(worker.queued(), 2u);
  release.set_value();
  ASSERT_TRUE(updates.WaitFor(3));
  EXPECT_EQ(updates.got.back().trajectory.size(), 3u);  // First, 12 and 15.
  EXPECT_DOUBLE_EQ(updates.got.back().trajectory[1].t_s, 12 * 0.2);

  worker.Reset("ugv1");
  worker.Submit("ugv1", drive.Scan(20), drive.poses[20], 10.0);
  ASSERT_TRUE(updates.WaitFor(4));
  EXPECT_EQ(updates.got.back().trajectory.size(), 1u);  // A new filter.
  worker.Stop();
  worker.Submit("ugv1", drive.Scan(30), drive.poses[30], 11.0);  // Ignored.
  EXPECT_EQ(worker.queued(), 0u);
}

}  // namespace
}  // namespace canary::server
