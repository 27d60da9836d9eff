// The station's core services made and joined in one place: the database
// and its health, the gas maps and sensors, the alarms and their rules, a
// reading's pipeline, the readings recorder, the site frame's tie to WGS84
// and the commands. What they tell each other is wired here; what leaves
// the core (to the dashboards, the robots' links, the 3D map, the pipeline's
// next turn) goes through the Display and Hooks. Pipeline thread, like the
// services.
#ifndef CANARY_SERVER_CORE_CORE_SERVICES_H_
#define CANARY_SERVER_CORE_CORE_SERVICES_H_

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/geo/local_frame.h"
#include "common/result.h"
#include "server/core/alarm_book.h"
#include "server/core/clock.h"
#include "server/core/command_tracker.h"
#include "server/core/display.h"
#include "server/core/gas_alarms.h"
#include "server/core/gas_maps.h"
#include "server/core/gas_pipeline.h"
#include "server/core/gas_sensors.h"
#include "server/core/readings_recorder.h"
#include "server/core/sensor_records.h"
#include "server/core/site_frame_service.h"
#include "server/core/storage_health.h"
#include "server/workers/site_3d.h"
#include "server/workers/vision_worker.h"
#include "storage/sensor_store.h"
#include "storage/station_store.h"

namespace canary::server {

// The pipeline's database connections: how long a write waits for a lock
// another connection holds, and how long writes then fail at once.
inline constexpr std::chrono::milliseconds kPipelineBusyTimeout{100};
inline constexpr std::chrono::milliseconds kPipelineWriteBackoff{1000};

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

  // 'clock', 'display', 'site3d' (the 3D gas map) and 'vision' (the visual
  // feature map) outlive the services; the workers may be null. Reads
  // nothing yet: Load does.
  CoreServices(CoreOptions options, storage::StationStore store,
               const geo::LocalFrame& configured_frame, const Clock* clock,
               Display* display, Site3d* site3d, VisionWorker* vision,
               Hooks hooks);
  CoreServices(const CoreServices&) = delete;
  CoreServices& operator=(const CoreServices&) = delete;

  // What the database holds for a new run, once, before the pipeline
  // starts: the sensor records on their own connection to the file (an
  // error: the station cannot start), the site frame's tie, the visual
  // feature map (one that cannot be read is logged and left), and the
  // commands the last run sent that were never answered, timed out.
  Status Load();
  // The sensor records again if they changed (canary-calibrate and the
  // API's bump tests write them): whether they did. Cost: one counter read.
  bool ReloadSensorRecords();
  // A mission started on 'robot' (its sensors' bump test is used, and on
  // record once Load has run) or ended.
  void MissionStarted(const std::string& robot, Time started);
  void MissionEnded(const std::string& robot);
  // The visual feature map into the database when it changed: the
  // worker's snapshot, or with 'force' (at shutdown) the map now. A
  // refused save is offered again next time.
  void SaveFeatureMap(bool force);
  uint64_t sensor_record_reloads() const {
    return sensor_records ? sensor_records->reloads() : 0;
  }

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
  // The sensor records' own connection, and their reader; made by Load.
  std::optional<storage::SensorStore> sensor_store;
  std::optional<SensorRecords> sensor_records;

 private:
  const std::string db_path_;
  const Clock* const clock_;
  VisionWorker* const vision_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_CORE_CORE_SERVICES_H_
