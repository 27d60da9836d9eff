#include "server/app/planning_worker.h"

#include <chrono>

#include "common/logging.h"

namespace canary::server {

PlanningWorker::PlanningWorker(const MissionOptions& options, MapHandler on_map)
    : options_(options), on_map_(std::move(on_map)) {
  thread_ = std::thread([this] { Run(); });
}

PlanningWorker::~PlanningWorker() { Stop(); }

void PlanningWorker::SubmitMap(mapping::OccupancyGrid grid, uint64_t version) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_map_.emplace(std::move(grid), version);
  }
  wake_.notify_one();
}

bool PlanningWorker::Post(Job job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_ ||
        jobs_.size() >= static_cast<std::size_t>(options_.max_queued_jobs)) {
      counters_.jobs_refused++;
      return false;
    }
    jobs_.push_back(std::move(job));
  }
  wake_.notify_one();
  return true;
}

PlanningWorker::Map PlanningWorker::latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

void PlanningWorker::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    jobs_.clear();
    pending_map_.reset();
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PlanningWorker::Run() {
  while (true) {
    std::optional<std::pair<mapping::OccupancyGrid, uint64_t>> build;
    Job job;
    Map map;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] {
        return stop_ || pending_map_.has_value() || !jobs_.empty();
      });
      if (stop_) return;
      if (pending_map_ && (jobs_.empty() || !latest_)) {
        build = std::move(pending_map_);
        pending_map_.reset();
      } else {
        job = std::move(jobs_.front());
        jobs_.pop_front();
        map = latest_;
      }
    }
    if (job) {
      try {
        job(map);
      } catch (const std::exception& e) {
        CANARY_LOG(Error) << "planning job failed: " << e.what();
      }
      counters_.jobs_run++;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto built = mapping::BuildPlanningMap(
        build->first, build->second, options_.map,
        [this] { return stop_.load(); });
    const double took_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    if (!built) {
      if (built.error().code == "cancelled") {
        counters_.maps_cancelled++;
      } else {
        counters_.map_build_failures++;
        CANARY_LOG(Warning) << "planning map " << build->second
                            << " failed: " << built.error().message;
      }
      continue;
    }
    if (Map before = latest()) {
      built->changes = mapping::CompareObjects(before->objects, built->objects);
    }
    auto shared =
        std::make_shared<const mapping::PlanningMap>(std::move(built.value()));
    {
      std::lock_guard<std::mutex> lock(mutex_);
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
}

}  // namespace canary::server
