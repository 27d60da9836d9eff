#include "server/core/core_services.h"

#include "common/logging.h"

namespace canary::server {

CoreServices::CoreServices(CoreOptions options, storage::StationStore store_in,
                           const geo::LocalFrame& configured_frame,
                           const Clock* clock, Display* display_in,
                           Site3d* site3d, VisionWorker* vision, Hooks hooks_in)
    : hooks(std::move(hooks_in)),
      display(display_in),
      store(std::move(store_in)),
      health(options.db_path, clock),
      gas_maps(options.gas_maps),
      gas_sensors(options.gas_sensors),
      alarms(AlarmBookOptions{}, &store, &health,
             AlarmBook::Hooks{
                 [this](const storage::AlarmRecord& a, AlarmBook::Shown how,
                        bool stored, bool must_deliver) {
                   display->ShowAlarm(a, how, stored, must_deliver);
                 },
                 // Its lifecycle goes on from here (still open:
                 // the row says active).
                 [this](const storage::AlarmRecord& a) {
                   gas_alarms.StoredLate(a);
                 }}),
      gas_alarms(options.thresholds, &alarms, &store, &health),
      readings(ReadingsRecorderOptions{}, &store, &health),
      gas(GasPipelineOptions{}, &gas_sensors, &gas_maps, &gas_alarms, &alarms,
          &readings,
          GasPipeline::Hooks{
              [this](const GasShown& g) { display->ShowGas(g); },
              [site3d](const std::string& robot, const std::string& gas,
                       const std::string& unit, const Pose3& where,
                       double value, double t_s) {
                if (site3d == nullptr) return;
                if (auto st = site3d->AddGas(robot, gas, unit, where.x_m,
                                             where.y_m, where.z_m, value, t_s);
                    !st) {
                  CANARY_LOG(Debug) << "3D gas map refused a reading of "
                                    << robot << ": " << st.error().message;
                }
              }}),
      site_frame(
          options.site_fit, configured_frame, &store, clock,
          SiteFrameService::Hooks{
              hooks.slam_pose_at,
              [this](const geo::LocalFrame& tie) {
                alarms.ForEachInMemory([&](storage::AlarmRecord& a) {
                  if (a.georef == "site_frame") PlaceInWgs84(tie, a);
                });
              },
              [this] {
                hooks.later([this] { site_frame.ContinueRegeoreference(); });
              },
              [this] { display->ShowAllAgain(); },
              [this](const std::string& message) { health.Failed(message); }}),
      commands(CommandTrackerOptions{}, &store, clock,
               CommandTracker::Hooks{hooks.send_command,
                                     [this](const storage::CommandRecord& c) {
                                       display->ShowCommand(c);
                                       if (hooks.command_changed)
                                         hooks.command_changed(c);
                                     },
                                     [this](const std::string& message) {
                                       health.Failed(message);
                                     }}),
      db_path_(options.db_path),
      clock_(clock),
      vision_(vision) {}

Status CoreServices::Load() {
  // Said at once, before any write has had the chance to fail.
  if (!store.read_only().empty())
    health.Failed("the database is read-only: " + store.read_only());
  auto opened = storage::SensorStore::Open(db_path_);
  if (!opened) {
    return MakeError("storage_error", "cannot open the sensor records in " +
                                          db_path_ + ": " +
                                          opened.error().message);
  }
  sensor_store.emplace(std::move(*opened));
  if (!sensor_store->read_only().empty() && store.read_only().empty()) {
    health.Failed("the sensor records are read-only: " +
                  sensor_store->read_only());
  }
  // Both connections are written on the pipeline thread, which must keep
  // the live picture going while another process holds the database's
  // write lock: one short wait a second, then writes fail at once (alarms
  // shown, held and retried, acknowledgements held) until the lock is gone.
  store.SetLockWaits(kPipelineBusyTimeout, kPipelineWriteBackoff);
  sensor_store->SetLockWaits(kPipelineBusyTimeout, kPipelineWriteBackoff);
  readings.set_readings_store(&*sensor_store);
  sensor_records.emplace(&*sensor_store, &gas_sensors, &health);
  sensor_records->Reload();
  if (vision_ != nullptr) {
    if (auto map = store.LoadFeatureMap(); !map) {
      CANARY_LOG(Warning) << "could not read the visual feature map: "
                          << map.error().message;
    } else if (map->has_value()) {
      if (auto st = vision_->LoadMap(**map); !st) {
        CANARY_LOG(Warning) << "the saved visual feature map is unusable: "
                            << st.error().message;
      } else {
        CANARY_LOG(Info) << "visual feature map: " << vision_->landmark_count()
                         << " landmarks from the database";
      }
    }
  }
  site_frame.Load();
  if (auto n = store.ExpireUnansweredCommands(
          clock_->Now(), "the station stopped before the robot answered");
      n && *n > 0) {
    CANARY_LOG(Warning) << *n
                        << " command(s) sent by the last run were never "
                           "answered: marked timeout";
  }
  return OkStatus();
}

bool CoreServices::ReloadSensorRecords() {
  return sensor_records && sensor_records->Reload();
}

void CoreServices::MissionStarted(const std::string& robot, Time started) {
  // On record, so that a restarted station still knows the bump is used.
  if (sensor_records) {
    sensor_records->MissionStarted(robot, started);
  } else {
    gas_sensors.MissionStarted(robot, ToUnixSeconds(started));
  }
}

void CoreServices::MissionEnded(const std::string& robot) {
  gas_sensors.MissionEnded(robot);
}

void CoreServices::SaveFeatureMap(bool force) {
  if (vision_ == nullptr) return;
  // The worker writes the text form every minute or so; only the last save
  // at shutdown serialises here.
  const std::optional<std::string> text =
      force ? vision_->TakeChangedMap() : vision_->TakeSnapshot();
  if (!text) return;
  if (auto st = store.SaveFeatureMap(
          *text, static_cast<int64_t>(vision_->landmark_count()),
          clock_->Now());
      !st) {
    vision_->MarkMapUnsaved();  // Saved again at the next chance.
    health.Failed(st.error().message);
  }
}

}  // namespace canary::server
