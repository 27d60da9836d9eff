// Mission control's planning off the pipeline thread. The pipeline hands
// over a copy of the site map now and then (at most every rebuild_period_s
// while it changes); the worker turns it into a mapping::PlanningMap
// (objects, clearance raster, waypoint graph: about a second on a large
// map) and runs plan jobs (milliseconds) against the newest one built.
// A newer map replaces one still waiting; a build under way always
// finishes (cancelling it for each newer map would starve the planner
// while a robot maps). Jobs wait in a bounded queue; results go back
// through the job's own callback, on the worker thread (post them on).
#ifndef CANARY_SERVER_WORKERS_PLANNING_WORKER_H_
#define CANARY_SERVER_WORKERS_PLANNING_WORKER_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "mapping/grid/occupancy_grid.h"
#include "mapping/planning/frontiers.h"
#include "mapping/planning/path_planner.h"
#include "server/workers/worker_thread.h"

namespace canary::server {

struct MissionOptions {
  // "ellipse" (the papers' waypoint planner) or "grid" (A*).
  std::string planner = "ellipse";
  // Robot radius 0.3 m plus a margin of 0.25 m: the simulated P3-AT keeps
  // half a metre from walls on its legs, and a SLAM map's walls are a few
  // centimetres off.
  // A cell one beam has crossed (0.40 after one miss) counts as free: a
  // robot standing still has mapped its surroundings once (SLAM integrates
  // a scan only after the robot has moved), and it must be able to set
  // off. Its laser sees what it drives towards; replanning does the rest.
  mapping::PlanningMapOptions map = [] {
    mapping::PlanningMapOptions o;
    o.planner.grid.robot_radius_m = 0.3;
    o.planner.grid.margin_m = 0.25;
    o.planner.grid.free_probability = 0.45;
    return o;
  }();
  // A changed site map is handed to the planner at most this often.
  double rebuild_period_s = 3.0;
  int max_queued_jobs = 16;
  // Plans wait this long for the operator's confirmation.
  double plan_lifetime_s = 300;
  // A confirmed plan is refused if the robot has since moved this far from
  // its start.
  double max_start_drift_m = 1.5;
  // Explore: frontier goals only inside these, if set (an operator's area
  // of operations), and within this path length of the robot.
  std::optional<mapping::AreaBounds> explore_bounds;
  double explore_max_path_m = 150;
  // Frontier candidates planned to per step (nearest first by distance).
  int explore_candidates = 8;
  // A goal is given up after this many failed attempts to reach it; a
  // mission after this many replans in a row without progress.
  int max_attempts_per_goal = 2;
  int max_replans = 6;
  // Speed for the ETA until the robot's own average is known.
  double default_speed_mps = 0.4;
  // Gas-aware routes: standard deviations above the mean that count.
  double gas_sigmas = 1.0;
};

struct PlanningWorkerCounters {
  std::atomic<uint64_t> maps_built{0};
  std::atomic<uint64_t> maps_cancelled{0};
  std::atomic<uint64_t> map_build_failures{0};
  std::atomic<uint64_t> jobs_run{0};
  std::atomic<uint64_t> jobs_refused{0};  // The queue was full.
  std::atomic<double> last_build_s{0};
};

class PlanningWorker {
 public:
  using Map = std::shared_ptr<const mapping::PlanningMap>;
  // Runs on the worker with the newest built map (null when none could be
  // built yet).
  using Job = std::function<void(const Map& map)>;
  // Called on the worker after each build.
  using MapHandler = std::function<void(const Map& map)>;

  PlanningWorker(const MissionOptions& options, MapHandler on_map);
  ~PlanningWorker();
  PlanningWorker(const PlanningWorker&) = delete;
  PlanningWorker& operator=(const PlanningWorker&) = delete;

  // Any thread. Replaces a map still waiting.
  void SubmitMap(mapping::OccupancyGrid grid, uint64_t version);
  // The site map's owner, on its one thread: hands 'grid' over (a copy of
  // its tiles, to SubmitMap) when 'version' has not been handed over and
  // rebuild_period_s has passed since the last hand-over (the first goes at
  // once; version 0 never: nothing mapped yet). True when it did. Cost: a
  // copy of the grid when it does, nothing otherwise.
  bool OfferMap(const mapping::OccupancyGrid& grid, uint64_t version,
                std::chrono::steady_clock::time_point now);
  // Any thread. False (the job dropped) if max_queued_jobs wait already.
  // Jobs run before a waiting map is built (they take milliseconds, a
  // build up to a second), except while no map has been built yet.
  bool Post(Job job);
  // The newest built map (any thread).
  Map latest() const;
  // Waiting jobs are dropped (their callbacks never run); the build under
  // way is cancelled. Joins.
  void Stop();
  const PlanningWorkerCounters& counters() const { return counters_; }
  bool stopping() const { return worker_.stopping(); }

 private:
  // Under the worker's lock: what runs next.
  std::function<void()> TakeNext() CANARY_REQUIRES(worker_.mutex());
  // On the worker: builds the planning map of 'grid'.
  void Build(mapping::OccupancyGrid grid, uint64_t version);

  const MissionOptions options_;
  const MapHandler on_map_;
  PlanningWorkerCounters counters_;
  // OfferMap's: its caller's thread only.
  uint64_t offered_version_ = 0;
  std::chrono::steady_clock::time_point last_offer_{};
  std::optional<std::pair<mapping::OccupancyGrid, uint64_t>> pending_map_
      CANARY_GUARDED_BY(worker_.mutex());
  std::deque<Job> jobs_ CANARY_GUARDED_BY(worker_.mutex());
  Map latest_ CANARY_GUARDED_BY(worker_.mutex());
  WorkerThread worker_;  // Last: its thread reads the members above.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_WORKERS_PLANNING_WORKER_H_
