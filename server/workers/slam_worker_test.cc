#include "server/workers/slam_worker.h"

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

// A robot that reboots: its odometry starts again at zero where it stands.
// The new filter finds it in the old map and goes on in the old frame, so
// the map stays one map; a robot that is nowhere in its old map (or a
// worker told not to look) starts a new frame at its odometry.
TEST(SlamWorkerTest, AfterAResetTheNewFilterIsFoundInTheOldMap) {
  const Drive drive;
  Updates updates;
  SlamWorker worker(SmallFilter(),
                    [&](SlamUpdate u) { updates.Add(std::move(u)); });
  std::size_t expected = 0;
  for (std::size_t i = 0; i < 40; i += 3) {
    worker.Submit("ugv1", drive.Scan(i), drive.poses[i],
                  static_cast<double>(i));
    ASSERT_TRUE(updates.WaitFor(++expected));
  }
  worker.Reset("ugv1");
  const Pose2D odometry_origin = drive.poses[40];
  for (std::size_t i = 40; i < 60; i += 2) {
    const Pose2D odometry =
        mapping::Compose(mapping::Inverse(odometry_origin), drive.poses[i]);
    worker.Submit("ugv1", drive.Scan(i), odometry, static_cast<double>(i));
    ASSERT_TRUE(updates.WaitFor(++expected));
  }
  EXPECT_EQ(worker.counters().relocalized, 1u);
  EXPECT_EQ(worker.counters().relocalization_failed, 0u);
  const SlamUpdate& last = updates.got.back();
  EXPECT_EQ(last.trajectory.size(), 10u);  // The new filter's.
  EXPECT_NEAR(last.pose_in_map.x_m, drive.poses[58].x_m, 0.1);
  EXPECT_NEAR(last.pose_in_map.y_m, drive.poses[58].y_m, 0.1);
  EXPECT_NEAR(mapping::NormalizeAngle(last.pose_in_map.yaw_rad -
                                      drive.poses[58].yaw_rad),
              0.0, 0.05);
  // The correction carries the new odometry into the old frame.
  const Pose2D odometry_58 =
      mapping::Compose(mapping::Inverse(odometry_origin), drive.poses[58]);
  const Pose2D corrected =
      mapping::Compose(last.map_from_odometry, odometry_58);
  EXPECT_NEAR(corrected.x_m, drive.poses[58].x_m, 0.1);
  EXPECT_NEAR(corrected.y_m, drive.poses[58].y_m, 0.1);

  // Reset again, now in a round hall 12 m across: no straight wall of the
  // room's map follows its curve for more than a few beams. (A corridor
  // would not do: beside the pillar the room has two walls 3 m apart too.)
  std::vector<mapping::testing::Segment> elsewhere;
  for (int k = 0; k < 72; ++k) {
    const double a = k * M_PI / 36, b = (k + 1) * M_PI / 36;
    elsewhere.push_back(
        {6 * std::cos(a), 6 * std::sin(a), 6 * std::cos(b), 6 * std::sin(b)});
  }
  mapping::testing::ScanSpec spec;
  spec.beams = 181;
  spec.fov_rad = M_PI;
  spec.max_range_m = 20;
  worker.Reset("ugv1");
  worker.Submit("ugv1", mapping::testing::CastScan(elsewhere, {0, 0, 0}, spec),
                {0, 0, 0}, 100.0);
  ASSERT_TRUE(updates.WaitFor(++expected));
  EXPECT_EQ(worker.counters().relocalization_failed, 1u);
  EXPECT_EQ(updates.got.back().trajectory.size(), 1u);
  EXPECT_DOUBLE_EQ(updates.got.back().pose_in_map.x_m, 0.0);  // A new frame.
  worker.Stop();
}

// A robot carried off (or one whose own pose is wrong): reset with where
// the visual map puts it, the new filter is found there in the old map,
// farther from where the old filter left it than the search window
// reaches. Without the hint it is not found.
TEST(SlamWorkerTest, AResetWithAPoseHintIsFoundAtTheHint) {
  const Drive drive;
  for (const bool with_hint : {true, false}) {
    SCOPED_TRACE(with_hint);
    Updates updates;
    SlamWorker worker(SmallFilter(),
                      [&](SlamUpdate u) { updates.Add(std::move(u)); });
    std::size_t expected = 0;
    for (std::size_t i = 0; i < 40; i += 3) {
      worker.Submit("ugv1", drive.Scan(i), drive.poses[i],
                    static_cast<double>(i));
      ASSERT_TRUE(updates.WaitFor(++expected));
    }
    // Left at (9.8, 1.5); carried back to (2, 1.5): 7.8 m, past the 5 m
    // window.
    worker.Reset("ugv1",
                 with_hint ? std::optional(drive.poses[0]) : std::nullopt);
    const Pose2D odometry_origin = drive.poses[0];
    for (std::size_t i = 0; i <= 12; i += 3) {  // 0.6 m apart: all processed.
      const Pose2D odometry =
          mapping::Compose(mapping::Inverse(odometry_origin), drive.poses[i]);
      worker.Submit("ugv1", drive.Scan(i), odometry, 100.0 + i);
      ASSERT_TRUE(updates.WaitFor(++expected));
    }
    const SlamUpdate& last = updates.got.back();
    if (with_hint) {
      EXPECT_EQ(worker.counters().relocalized, 1u);
      EXPECT_NEAR(last.pose_in_map.x_m, drive.poses[12].x_m, 0.1);
      EXPECT_NEAR(last.pose_in_map.y_m, drive.poses[12].y_m, 0.1);
    } else {
      // Not found, or found at the wrong place: never where it is.
      EXPECT_FALSE(worker.counters().relocalized == 1u &&
                   std::hypot(last.pose_in_map.x_m - drive.poses[12].x_m,
                              last.pose_in_map.y_m - drive.poses[12].y_m) < 0.5)
          << last.pose_in_map.x_m << ", " << last.pose_in_map.y_m;
    }
    worker.Stop();
  }
}

}  // namespace
}  // namespace canary::server
