#include "server/core/sensor_records.h"

#include <utility>
#include <vector>

#include "common/logging.h"

namespace canary::server {

bool SensorRecords::Reload() {
  auto version = store_->ChangeCounter();
  if (!version) {
    health_->Failed(version.error().message);
    return false;
  }
  if (*version == version_) return false;
  auto calibrations = store_->ActiveCalibrations();
  auto bumps = store_->LatestEvents("bump");
  auto calibrated = store_->LatestEvents("calibration");
  if (!calibrations || !bumps || !calibrated) {
    const Error& e = !calibrations ? calibrations.error()
                     : !bumps      ? bumps.error()
                                   : calibrated.error();
    CANARY_LOG(Error) << "could not read the gas sensors' records: "
                      << e.message;
    return false;
  }
  if (store_->bad_records() > 0) {
    CANARY_LOG(Warning) << store_->bad_records()
                        << " calibration record(s) could not be read and are "
                           "left out; their sensors count as uncalibrated";
  }
  sensors_->SetRecords(*calibrations, *bumps, *calibrated);
  // Missions started before a restart (this station's own since are known
  // already). Without them the records still count.
  if (auto missions = store_->RecentMissionStarts(kMissionStartsLoaded)) {
    std::vector<std::pair<std::string, double>> starts_s;
    starts_s.reserve(missions->size());
    for (const auto& [robot, t] : *missions) {
      starts_s.emplace_back(robot, ToUnixSeconds(t));
    }
    sensors_->AddMissionStarts(starts_s);
  } else {
    CANARY_LOG(Error) << "could not read the missions' starts (a bump test "
                         "covers one): "
                      << missions.error().message;
  }
  if (version_ >= 0) {
    CANARY_LOG(Info) << "gas sensor records changed: " << calibrations->size()
                     << " calibrated sensor(s)";
  }
  version_ = *version;
  reloads_++;
  return true;
}

void SensorRecords::MissionStarted(const std::string& robot, Time started) {
  sensors_->MissionStarted(robot, ToUnixSeconds(started));
  if (auto st = store_->InsertMissionStart(robot, started); !st) {
    health_->Failed(st.error().message);
  }
}

}  // namespace canary::server
