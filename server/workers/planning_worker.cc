#include "server/workers/planning_worker.h"

#include <chrono>

#include "common/logging.h"

namespace canary::server {

PlanningWorker::PlanningWorker(const MissionOptions& options, MapHandler on_map)
    : options_(options),
      on_map_(std::move(on_map)),
      worker_(WorkerThreadOptions{.name = "planning"}) {
  worker_.Start(
      [this]() CANARY_REQUIRES(worker_.mutex()) {
        return pending_map_.has_value() || !jobs_.empty();
      },
      [this]() CANARY_REQUIRES(worker_.mutex()) { return TakeNext(); });
}

PlanningWorker::~PlanningWorker() { Stop(); }

void PlanningWorker::SubmitMap(mapping::OccupancyGrid grid, uint64_t version) {
  {
    MutexLock lock(worker_.mutex());
    pending_map_.emplace(std::move(grid), version);
  }
  worker_.Notify();
}

bool PlanningWorker::OfferMap(const mapping::OccupancyGrid& grid,
                              uint64_t version,
                              std::chrono::steady_clock::time_point now) {
  if (version == offered_version_) return false;
  if (offered_version_ != 0 &&
      now - last_offer_ <
          std::chrono::duration<double>(options_.rebuild_period_s)) {
    return false;
  }
  last_offer_ = now;
  offered_version_ = version;
  SubmitMap(grid.CopyOfTiles(grid.AllTiles()), version);
  return true;
}

bool PlanningWorker::Post(Job job) {
  {
    MutexLock lock(worker_.mutex());
    if (worker_.stopping() ||
        jobs_.size() >= static_cast<std::size_t>(options_.max_queued_jobs)) {
      counters_.jobs_refused++;
      return false;
    }
    jobs_.push_back(std::move(job));
  }
  worker_.Notify();
  return true;
}

PlanningWorker::Map PlanningWorker::latest() const {
  MutexLock lock(worker_.mutex());
  return latest_;
}

void PlanningWorker::Stop() {
  worker_.Stop([this]() CANARY_REQUIRES(worker_.mutex()) {
    jobs_.clear();
    pending_map_.reset();
  });
}

std::function<void()> PlanningWorker::TakeNext() {
  // Jobs take milliseconds, a build up to a second: jobs first, unless no
  // map has been built yet.
  if (pending_map_ && (jobs_.empty() || !latest_)) {
    auto build = std::move(*pending_map_);
    pending_map_.reset();
    return [this, build = std::make_shared<decltype(build)>(std::move(build))] {
      Build(std::move(build->first), build->second);
    };
  }
  Job job = std::move(jobs_.front());
  jobs_.pop_front();
  return [this, job = std::move(job), map = latest_] {
    // What a job throws is the worker's to log; it still counts as run.
    struct Count {
      std::atomic<uint64_t>& n;
      ~Count() { n++; }
    } count{counters_.jobs_run};
    job(map);
  };
}

void PlanningWorker::Build(mapping::OccupancyGrid grid, uint64_t version) {
  const auto t0 = std::chrono::steady_clock::now();
  auto built = mapping::BuildPlanningMap(grid, version, options_.map,
                                         [this] { return worker_.stopping(); });
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  if (!built) {
    if (built.error().code == "cancelled") {
      counters_.maps_cancelled++;
    } else {
      counters_.map_build_failures++;
      CANARY_LOG(Warning) << "planning map " << version
                          << " failed: " << built.error().message;
    }
    return;
  }
  if (Map before = latest()) {
    built->changes = mapping::CompareObjects(before->objects, built->objects);
  }
  auto shared =
      std::make_shared<const mapping::PlanningMap>(std::move(built.value()));
  {
    MutexLock lock(worker_.mutex());
    latest_ = shared;
  }
  counters_.maps_built++;
  counters_.last_build_s = took_s;
  try {
    if (on_map_) on_map_(shared);
  } catch (const std::exception& e) {
    CANARY_LOG(Error) << "planning map handler failed: " << e.what();
  }
}

}  // namespace canary::server
