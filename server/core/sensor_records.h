// The gas sensors' records in the database, in step with GasSensors:
// calibrations, bump tests and calibration events reloaded when they changed
// (canary-calibrate and the API write them beside the station; one counter
// read tells), the missions' starts kept so that a restarted station still
// knows which missions a bump test covers. Pipeline thread; not
// thread-safe, except reloads().
#ifndef CANARY_SERVER_CORE_SENSOR_RECORDS_H_
#define CANARY_SERVER_CORE_SENSOR_RECORDS_H_

#include <atomic>
#include <cstdint>
#include <string>

#include "common/time.h"
#include "server/core/gas_sensors.h"
#include "server/core/storage_health.h"
#include "storage/sensor_store.h"

namespace canary::server {

class SensorRecords {
 public:
  // As many mission starts as GasSensors keeps.
  static constexpr int64_t kMissionStartsLoaded = 64;

  // Everything outlives this.
  SensorRecords(storage::SensorStore* store, GasSensors* sensors,
                StorageHealth* health)
      : store_(store), sensors_(sensors), health_(health) {}

  // Reads the records into GasSensors when they changed since the last
  // call (the first call always reads): whether they did. A read that
  // fails leaves the sensors as they were (logged; retried next call).
  // Cost: one counter read, and when changed a read of every active
  // calibration and the latest events.
  bool Reload();
  // A mission started: on record (errors go to the database's health).
  void MissionStarted(const std::string& robot, Time started);

  uint64_t reloads() const { return reloads_.load(); }

 private:
  storage::SensorStore* const store_;
  GasSensors* const sensors_;
  StorageHealth* const health_;
  int64_t version_ = -1;  // The records' change counter when last read.
  std::atomic<uint64_t> reloads_{0};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_SENSOR_RECORDS_H_
