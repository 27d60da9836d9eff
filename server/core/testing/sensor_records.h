// For the core and api tests: the sensor records the gas tests share.
#ifndef CANARY_SERVER_CORE_TESTING_SENSOR_RECORDS_H_
#define CANARY_SERVER_CORE_TESTING_SENSOR_RECORDS_H_

#include "common/time.h"
#include "mapping/gas/sensor_calibration.h"
#include "storage/sensor_store.h"

namespace canary::server::testing {

// Calibration 7 (version 2) of robot ugv1's electrochemical CO cell "co",
// by maria at 'created': 0.4 uA at zero, 0.07 uA per ppm, signals -5 to
// 100 uA, up to 500 ppm; it reads 0.2 ppm per ppm of H2.
inline storage::CalibrationRecord LinearCoCalibration(Time created) {
  storage::CalibrationRecord c;
  c.id = 7;
  c.version = 2;
  c.robot = "ugv1";
  c.sensor_id = "co";
  c.gas = "CO";
  c.model.kind = mapping::CalibrationKind::kLinear;
  c.model.signal_unit = "uA";
  c.model.zero_signal = 0.4;
  c.model.sensitivity = 0.07;
  c.model.signal_min = -5;
  c.model.signal_max = 100;
  c.model.range_max = 500;
  c.cross_sensitivity = {{"H2", 0.2}};
  c.created_by = "maria";
  c.created = created;
  return c;
}

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_CORE_TESTING_SENSOR_RECORDS_H_
