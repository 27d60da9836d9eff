// The station's gas sensors: their records reloaded when canary-calibrate
// (or the API, server/api/sensors_api.h) changes them
// (server/core/sensor_records.h), and the robot panel's sensor list.
#include "common/time.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"

namespace canary::server {

void Station::ReloadSensorRecords() {
  if (!core_->ReloadSensorRecords()) return;
  for (auto& [id, r] : link_->robots) r.dirty = true;  // Panels show it.
}

std::vector<SensorPanel> Station::SensorsOf(const RobotState& robot) const {
  return core_->gas_sensors.RobotSensors(robot.view.id, ToUnixSeconds(Now()));
}

}  // namespace canary::server
