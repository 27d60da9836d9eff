// The station's core services made and joined in one place: the database
// and its health, the gas maps and sensors, the alarms and their rules, a
// reading's pipeline, the readings recorder, the site frame's tie to WGS84
// and the commands. What they tell each other is wired here; what leaves
// the core (to the dashboards, the robots' links, the 3D map, the pipeline's
// next turn) goes through Hooks. Pipeline thread, like the services.
#ifndef CANARY_SERVER_CORE_CORE_SERVICES_H_
#define CANARY_SERVER_CORE_CORE_SERVICES_H_

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/geo/local_frame.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/command_tracker.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_maps.h"
#include "server/core/gas_pipeline.h"
#include "server/core/gas_sensors.h"
#include "server/core/readings_recorder.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "storage/station_store.h"

namespace canary::server {

struct CoreOptions {
  std::string db_path;  // Named in the database's health.
  GasMapsOptions gas_maps;
  GasSensorOptions gas_sensors;
  std::vector<mapping::GasThresholds> thresholds;
  SiteFrameOptions site_fit;
};

struct CoreServices {
  struct Hooks {
    // An alarm to the dashboards (AlarmBook::Hooks::show).
    std::function<void(const storage::AlarmRecord& alarm, AlarmBook::Shown how,
                       bool stored, bool must_deliver)>
        alarm_shown;
    // GasPipeline::Hooks: a reading to the dashboards, one to the 3D map.
    GasPipeline::Hooks gas;
    // SiteFrameService::Hooks::slam_pose_at.
    std::function<std::optional<mapping::Pose2D>(const std::string& robot,
                                                 double t_s)>
        slam_pose_at;
    // Runs 'work' on a later turn of the pipeline.
    std::function<void(std::function<void()> work)> later;
    // Every stored alarm has its position from a new tie: the dashboards
    // need a new snapshot.
    std::function<void()> regeoreferenced;
    // CommandTracker::Hooks: onto the robot's link; a state changed.
    std::function<bool(const storage::CommandRecord&)> send_command;
    std::function<void(const storage::CommandRecord&)> command_changed;
  };

  // 'clock' outlives the services. Reads nothing yet (SiteFrameService's
  // Load, at start, does).
  CoreServices(CoreOptions options, storage::StationStore store,
               const geo::LocalFrame& configured_frame, const Clock* clock,
               Hooks hooks);
  CoreServices(const CoreServices&) = delete;
  CoreServices& operator=(const CoreServices&) = delete;

  const Hooks hooks;
  storage::StationStore store;
  StorageHealth health;  // Whether the database takes writes.
  GasMaps gas_maps;      // Per gas, all robots.
  GasSensors gas_sensors;
  AlarmBook alarms;           // As stored, held and retried.
  GasAlarms gas_alarms;       // Readings judged, the robots' warnings watched.
  ReadingsRecorder readings;  // Readings and corrections on their way.
  GasPipeline gas;            // A reading's way to the maps and the rules.
  SiteFrameService site_frame;
  CommandTracker commands;  // From issue to final state.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_CORE_SERVICES_H_
