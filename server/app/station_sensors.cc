// The station's gas sensors: their records reloaded when canary-calibrate
// (or the API, server/api/sensors_api.h) changes them, and the robot
// panel's sensor list.
#include "common/logging.h"
#include "common/time.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"

namespace canary::server {

using Json = nlohmann::json;

namespace {

// As many as GasSensors keeps.
constexpr int64_t kMissionStartsLoaded = 64;

}  // namespace

void Station::ReloadSensorRecords() {
  if (!sensor_store_) return;
  auto version = sensor_store_->ChangeCounter();
  if (!version) return storage_health_.Failed(version.error().message);
  if (*version == sensor_records_version_) return;
  auto calibrations = sensor_store_->ActiveCalibrations();
  auto bumps = sensor_store_->LatestEvents("bump");
  auto calibrated = sensor_store_->LatestEvents("calibration");
  if (!calibrations || !bumps || !calibrated) {
    const Error& e = !calibrations ? calibrations.error()
                     : !bumps      ? bumps.error()
                                   : calibrated.error();
    CANARY_LOG(Error) << "could not read the gas sensors' records: "
                      << e.message;
    return;
  }
  if (sensor_store_->bad_records() > 0) {
    CANARY_LOG(Warning) << sensor_store_->bad_records()
                        << " calibration record(s) could not be read and are "
                           "left out; their sensors count as uncalibrated";
  }
  gas_sensors_.SetRecords(*calibrations, *bumps, *calibrated);
  // Missions started before a restart (this station's own since are known
  // already). Without them the records still count.
  if (auto missions =
          sensor_store_->RecentMissionStarts(kMissionStartsLoaded)) {
    std::vector<std::pair<std::string, double>> starts_s;
    starts_s.reserve(missions->size());
    for (const auto& [robot, t] : *missions) {
      starts_s.emplace_back(robot, ToUnixSeconds(t));
    }
    gas_sensors_.AddMissionStarts(starts_s);
  } else {
    CANARY_LOG(Error) << "could not read the missions' starts (a bump test "
                         "covers one): "
                      << missions.error().message;
  }
  if (sensor_records_version_ >= 0) {
    CANARY_LOG(Info) << "gas sensor records changed: " << calibrations->size()
                     << " calibrated sensor(s)";
  }
  sensor_records_version_ = *version;
  counters_.sensor_record_reloads++;
  for (auto& [id, r] : robots_) r.dirty = true;  // Panels show it.
}

std::vector<SensorPanel> Station::SensorsOf(const RobotState& robot) const {
  return gas_sensors_.RobotSensors(robot.view.id, ToUnixSeconds(Now()));
}

}  // namespace canary::server
