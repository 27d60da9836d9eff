// What the station keeps of every gas reading (with its raw signal and
// calibration, so history can be recomputed when a sensor is recalibrated)
// and of each robot boot's odometry corrections (they place the readings
// that carry the robot's own pose, also after a restart): queued as they
// come and written a batch per flush, one transaction each, the corrections
// first. A database that refuses a batch keeps it for the next flush; one
// that cannot keep up loses the oldest waiting, counted, never unbounded
// memory. Pipeline thread only; not thread-safe.
#ifndef CANARY_SERVER_CORE_READINGS_RECORDER_H_
#define CANARY_SERVER_CORE_READINGS_RECORDER_H_

#include <cstddef>
#include <cstdint>
#include <deque>

#include "server/core/storage_health.h"
#include "storage/sensor_store.h"
#include "storage/station_store.h"

namespace canary::server {

struct ReadingsRecorderOptions {
  // Waiting at most, each kind; beyond, the oldest are dropped (counted).
  std::size_t max_pending_readings = 100'000;
  std::size_t max_pending_corrections = 100'000;
};

class ReadingsRecorder {
 public:
  struct Counters {
    uint64_t readings_stored = 0;
    uint64_t reading_batches_failed = 0;
    uint64_t readings_dropped = 0;  // Never stored: the queue was full.
    uint64_t corrections_stored = 0;
    uint64_t correction_batches_failed = 0;
    uint64_t corrections_dropped = 0;
  };

  // 'corrections' and 'health' outlive the recorder.
  ReadingsRecorder(ReadingsRecorderOptions options,
                   storage::StationStore* corrections, StorageHealth* health)
      : options_(options), corrections_store_(corrections), health_(health) {}

  // Where readings go (the sensor records' database), once it is open;
  // until then they wait. 'readings' outlives the recorder.
  void set_readings_store(storage::SensorStore* readings) {
    readings_store_ = readings;
  }

  void AddReading(storage::GasReadingRecord reading);
  void AddCorrection(const storage::OdometryCorrectionRecord& correction);
  // Writes what waits: the corrections, then the readings. O(waiting).
  void Flush();

  std::size_t pending_readings() const { return readings_.size(); }
  std::size_t pending_corrections() const { return corrections_.size(); }
  const Counters& counters() const { return counters_; }

 private:
  const ReadingsRecorderOptions options_;
  storage::StationStore* const corrections_store_;
  StorageHealth* const health_;
  storage::SensorStore* readings_store_ = nullptr;
  std::deque<storage::GasReadingRecord> readings_;
  std::deque<storage::OdometryCorrectionRecord> corrections_;
  Counters counters_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_READINGS_RECORDER_H_
