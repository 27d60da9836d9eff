#include "server/workers/slam_worker.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <iterator>
#include <utility>

#include "common/logging.h"

namespace canary::server {

using Clock = std::chrono::steady_clock;

SlamWorker::SlamWorker(const SlamWorkerOptions& options,
                       UpdateHandler on_update)
    : options_(options),
      on_update_(std::move(on_update)),
      worker_(WorkerThreadOptions{
          .name = "SLAM",
          // Patches whose period has passed go out while robots stand still.
          .period = std::chrono::duration_cast<std::chrono::milliseconds>(
              std::chrono::duration<double>(
                  std::max(0.01, options.map_period_s)))}) {
  worker_.Start(
      [this]() CANARY_REQUIRES(worker_.mutex()) { return !queues_.empty(); },
      [this]() CANARY_REQUIRES(worker_.mutex()) { return TakeNext(); },
      [this] { PublishOverdueMaps(); });
}

SlamWorker::~SlamWorker() { Stop(); }

void SlamWorker::Submit(const std::string& robot, mapping::LaserScan scan,
                        const mapping::Pose2D& odometry_pose, double t_s) {
  counters_.scans_submitted++;
  {
    MutexLock lock(worker_.mutex());
    if (worker_.stopping()) return;
    // The filter would skip it (it moves on by odometry alone there).
    auto last = last_queued_odometry_.find(robot);
    if (last != last_queued_odometry_.end()) {
      const mapping::Pose2D step =
          mapping::Compose(mapping::Inverse(last->second), odometry_pose);
      if (std::hypot(step.x_m, step.y_m) < options_.slam.linear_update_m &&
          std::abs(step.yaw_rad) < options_.slam.angular_update_rad) {
        counters_.scans_skipped++;
        return;
      }
    }
    last_queued_odometry_[robot] = odometry_pose;
    auto& queue = queues_[robot];
    while (static_cast<int>(queue.size()) >=
           std::max(1, options_.max_queued_scans)) {
      queue.pop_front();
      counters_.scans_dropped++;
    }
    queue.push_back({std::move(scan), odometry_pose, t_s});
  }
  worker_.Notify();
}

void SlamWorker::Reset(const std::string& robot,
                       std::optional<mapping::Pose2D> pose_hint_in_map) {
  MutexLock lock(worker_.mutex());
  queues_.erase(robot);
  last_queued_odometry_.erase(robot);
  resets_[robot]++;
  if (pose_hint_in_map) {
    hints_[robot] = *pose_hint_in_map;
  } else {
    hints_.erase(robot);
  }
}

void SlamWorker::Stop() {
  worker_.Stop([this]() CANARY_REQUIRES(worker_.mutex()) { queues_.clear(); });
}

std::size_t SlamWorker::queued() const {
  MutexLock lock(worker_.mutex());
  std::size_t n = 0;
  for (const auto& [robot, queue] : queues_) n += queue.size();
  return n;
}

std::function<void()> SlamWorker::TakeNext() {
  // Round robin, so one fast robot cannot starve the others.
  auto it = queues_.upper_bound(last_served_);
  if (it == queues_.end()) it = queues_.begin();
  std::string robot = it->first;
  auto job = std::make_shared<Job>(std::move(it->second.front()));
  it->second.pop_front();
  if (it->second.empty()) queues_.erase(it);
  const uint64_t generation = resets_[robot];
  std::optional<mapping::Pose2D> hint;
  if (auto h = hints_.find(robot); h != hints_.end()) {
    hint = h->second;
    hints_.erase(h);
  }
  last_served_ = robot;
  return [this, robot = std::move(robot), job, generation, hint] {
    uint64_t& current = filter_generation_[robot];
    if (current != generation) {
      auto old = filters_.find(robot);
      if (options_.relocalize_after_reset && old != filters_.end() &&
          old->second.slam && old->second.slam->stats().processed > 0) {
        relocalize_.insert_or_assign(
            robot,
            Relocalization{old->second.slam->BestMap(), old->second.published,
                           hint.value_or(old->second.last_pose)});
      }
      filters_.erase(robot);
      current = generation;
    }
    RunOrRestart(robot, [&] { Process(robot, std::move(*job)); });
  };
}

void SlamWorker::RunOrRestart(const std::string& robot,
                              const std::function<void()>& work) {
  try {
    work();
  } catch (const std::exception& e) {
    // Out of memory, most likely: this robot's filter starts over rather
    // than the station going down.
    CANARY_LOG(Error) << "SLAM for robot " << robot
                      << " failed and restarts: " << e.what();
    filters_.erase(robot);
  }
}

void SlamWorker::Process(const std::string& robot, Job job) {
  Filter& filter = filters_[robot];
  if (!filter.slam) {
    filter.slam = std::make_unique<mapping::RbpfSlam>(options_.slam);
    filter.published = mapping::OccupancyGrid(options_.slam.grid);
    auto from = relocalize_.find(robot);
    if (from != relocalize_.end()) {
      Relocalization r = std::move(from->second);
      relocalize_.erase(from);
      Relocalize(robot, filter, std::move(r), job.scan);
    }
  }
  const std::size_t processed_before = filter.slam->stats().processed;
  const auto pose = filter.slam->AddScan(job.scan, job.odometry_pose, job.t_s);
  if (!pose) {
    counters_.scans_rejected++;
    return;
  }
  if (filter.slam->stats().processed == processed_before) return;
  filter.last_t_s = job.t_s;
  filter.last_pose = *pose;
  filter.last_map_from_odometry =
      mapping::Compose(*pose, mapping::Inverse(job.odometry_pose));
  filter.map_pending = true;
  const bool map_due = !filter.any_map_sent ||
                       Clock::now() - filter.last_map >=
                           std::chrono::duration<double>(options_.map_period_s);
  counters_.updates++;
  Publish(robot, filter, map_due);
}

void SlamWorker::Relocalize(const std::string& robot, Filter& filter,
                            Relocalization from,
                            const mapping::LaserScan& scan) {
  const auto match = mapping::MatchCorrelative(
      from.map, mapping::ScanToPoints(scan, options_.slam.max_range_m),
      from.last_pose, options_.relocalization);
  if (!match || !filter.slam->StartIn(from.map, match->pose_in_map)) {
    counters_.relocalization_failed++;
    CANARY_LOG(Warning) << "SLAM for robot " << robot
                        << ": not found in its old map after a reset; "
                           "its map starts a new frame";
    return;
  }
  // Patches go on from what the dashboards already have.
  filter.published = std::move(from.published);
  counters_.relocalized++;
  CANARY_LOG(Info) << "SLAM for robot " << robot
                   << ": found in its old map after a reset (score "
                   << match->score << ")";
}

void SlamWorker::Publish(const std::string& robot, Filter& filter,
                         bool with_map) {
  SlamUpdate update;
  update.robot = robot;
  update.t_s = filter.last_t_s;
  update.pose_in_map = filter.last_pose;
  update.map_from_odometry = filter.last_map_from_odometry;
  update.trajectory = filter.slam->BestTrajectory();
  update.stats = filter.slam->stats();
  update.particles = options_.slam.particles;
  if (with_map) {
    const mapping::OccupancyGrid& best = filter.slam->BestMap();
    const auto changed = best.TilesChangedSince(filter.published);
    update.map_patch = best.CopyOfTiles(changed);
    const auto kept = update.map_patch->AllTiles();  // Sorted, as 'changed'.
    std::set_difference(changed.begin(), changed.end(), kept.begin(),
                        kept.end(), std::back_inserter(update.map_removed));
    // Keeping a copy makes the filter's next write to any of these tiles
    // copy it first, which is how the next patch finds what changed.
    filter.published = best;
    filter.last_map = Clock::now();
    filter.any_map_sent = true;
    filter.map_pending = false;
  }
  on_update_(std::move(update));
}

void SlamWorker::PublishOverdueMaps() {
  const auto now = Clock::now();
  std::vector<std::string> due;
  for (const auto& [robot, filter] : filters_) {
    if (filter.slam && filter.map_pending &&
        now - filter.last_map >=
            std::chrono::duration<double>(options_.map_period_s))
      due.push_back(robot);
  }
  // RunOrRestart may erase a filter: look each up again.
  for (const std::string& robot : due) {
    RunOrRestart(robot, [&] { Publish(robot, filters_.at(robot), true); });
  }
}

}  // namespace canary::server
