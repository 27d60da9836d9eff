// The station's core services made and joined in one place: the database
// and its health, the gas maps and sensors, the alarms and their rules, a
// reading's pipeline, the readings recorder, the site frame's tie to WGS84
// and the commands. What they tell each other is wired here; what leaves
// the core (to the dashboards, the robots' links, the 3D map, the pipeline's
// next turn) goes through the Display and Hooks. Pipeline thread, like the
// services.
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
#include "server/core/display.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_maps.h"
#include "server/core/gas_pipeline.h"
#include "server/core/gas_sensors.h"
#include "server/core/readings_recorder.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/workers/site_3d.h"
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
    // SiteFrameService::Hooks::slam_pose_at.
    std::function<std::optional<mapping::Pose2D>(const std::string& robot,
                                                 double t_s)>
        slam_pose_at;
    // Runs 'work' on a later turn of the pipeline.
    std::function<void(std::function<void()> work)> later;
    // Puts a command on its robot's link (CommandTracker::Hooks::send).
    std::function<bool(const storage::CommandRecord&)> send_command;
    // A command's state changed, after it was shown; may be empty.
    std::function<void(const storage::CommandRecord&)> command_changed;
  };

  // 'clock', 'display' and 'site3d' (the 3D gas map; may be null) outlive
  // the services. Reads nothing yet (SiteFrameService's Load, at start,
  // does).
  CoreServices(CoreOptions options, storage::StationStore store,
               const geo::LocalFrame& configured_frame, const Clock* clock,
               Display* display, Site3d* site3d, Hooks hooks);
  CoreServices(const CoreServices&) = delete;
  CoreServices& operator=(const CoreServices&) = delete;

  const Hooks hooks;
  Display* const display;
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
