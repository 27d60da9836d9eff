#include "server/core/readings_recorder.h"

#include <iterator>
#include <utility>
#include <vector>

namespace canary::server {

void ReadingsRecorder::AddReading(storage::GasReadingRecord reading) {
  readings_.push_back(std::move(reading));
  while (readings_.size() > options_.max_pending_readings) {
    readings_.pop_front();
    counters_.readings_dropped++;
  }
}

void ReadingsRecorder::AddCorrection(
    const storage::OdometryCorrectionRecord& correction) {
  corrections_.push_back(correction);
  while (corrections_.size() > options_.max_pending_corrections) {
    corrections_.pop_front();
    counters_.corrections_dropped++;
  }
}

void ReadingsRecorder::Flush() {
  // The odometry corrections go with the readings they place: on the same
  // turn, so a restart loses at most one flush of either.
  if (!corrections_.empty()) {
    const std::vector<storage::OdometryCorrectionRecord> batch(
        corrections_.begin(), corrections_.end());
    if (auto st = corrections_store_->SaveOdometryCorrections(batch); !st) {
      counters_.correction_batches_failed++;
      health_->Failed(st.error().message);  // Kept for the next flush.
    } else {
      counters_.corrections_stored += corrections_.size();
      corrections_.clear();
    }
  }
  if (readings_store_ == nullptr || readings_.empty()) return;
  std::vector<storage::GasReadingRecord> batch(
      std::make_move_iterator(readings_.begin()),
      std::make_move_iterator(readings_.end()));
  readings_.clear();
  auto stored = readings_store_->InsertReadings(batch);
  if (!stored) {
    // Kept for the next flush (bounded where they are added).
    counters_.reading_batches_failed++;
    readings_.assign(std::make_move_iterator(batch.begin()),
                     std::make_move_iterator(batch.end()));
    health_->Failed(stored.error().message);
    return;
  }
  counters_.readings_stored += static_cast<uint64_t>(*stored);
}

}  // namespace canary::server
