// The API layer assembled: every /api/ handler (one per resource), the
// routes of the station's own state (health, the robots, the map and
// trajectory downloads), the planning map's JSON and the router in front of
// them, made from the core services they serve and a few station hooks.
// The station makes one and hands it the HTTP session's requests; it owns
// the handlers' counters. Thread-safe as the router is (api_router.h says
// which thread answers what).
#ifndef CANARY_SERVER_API_API_SERVICE_H_
#define CANARY_SERVER_API_API_SERVICE_H_

#include <boost/asio/io_context.hpp>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mapping/grid/occupancy_grid.h"
#include "server/api/alarms_api.h"
#include "server/api/api_router.h"
#include "server/api/commands_api.h"
#include "server/api/gas_maps_api.h"
#include "server/api/missions_api.h"
#include "server/api/planning_map_cache.h"
#include "server/api/robots_api.h"
#include "server/api/sensors_api.h"
#include "server/api/site_3d_api.h"
#include "server/core/core_services.h"
#include "server/core/display.h"
#include "server/core/robot_directory.h"
#include "server/core/robot_view.h"

namespace canary::server {

class ApiService {
 public:
  struct Deps {
    // What the handlers read and change; all outlive the service.
    CoreServices* core = nullptr;
    MissionControl* missions = nullptr;
    const MissionOptions* mission_options = nullptr;
    Site3d* site3d = nullptr;
    VisionWorker* vision = nullptr;
    const mapping::OccupancyGrid* grid = nullptr;  // The site map.
    AuthService* auth = nullptr;
    const Clock* clock = nullptr;
    bool tls = false;  // The port serves TLS (origins must be https).
    // Where the pipeline's routes and the accounts' calls run.
    boost::asio::io_context* pipeline = nullptr;
    boost::asio::io_context* accounts = nullptr;

    // The robots of this run (pipeline thread).
    const RobotDirectory* robots = nullptr;
    // An acknowledgement to the dashboards.
    Display* display = nullptr;

    // Station hooks, all called on the pipeline thread.
    // A sensor record was added (a bump test): reload them.
    std::function<void()> sensor_records_changed;
    // Records, sends and shows an operator's command (commands_api.h).
    std::function<Result<storage::CommandRecord>(
        const std::string& robot, const robot_link::CommandArgs& args,
        const Actor& actor)>
        issue_command;
    // A relocalisation applied to the robot's SLAM (site_3d_api.h).
    std::function<std::string(const std::string& robot,
                              const mapping::Pose2D& seen, double frame_t_s)>
        apply_visual_pose;
    // The body of /api/health.
    std::function<nlohmann::json()> health_json;
  };

  explicit ApiService(Deps deps);
  ApiService(const ApiService&) = delete;
  ApiService& operator=(const ApiService&) = delete;

  // The sensor records' own connection, once the station has opened it
  // (before it starts); until then the routes that read it answer 503.
  void set_sensor_store(storage::SensorStore* store) {
    sensors_.set_store(store);
  }

  // Network threads: an /api/ request, answered once through 'respond' on
  // whichever thread answers (api_router.h).
  void Handle(const HttpRequest& request, const std::string& remote,
              Respond respond) {
    router_.Handle(request, remote, std::move(respond));
  }
  // A dashboard file: nullopt to serve it, else the answer.
  std::optional<HttpResponse> CheckFileAccess(
      const HttpRequest& request) const {
    return router_.CheckFileAccess(request);
  }

  // Planning worker: a new planning map's JSON for GET /api/planning/map.
  // Cost: its JSON.
  void SetPlanningMap(const mapping::PlanningMap& map, double build_s) {
    planning_map_.Set(map, build_s);
  }

  const ApiCounters& counters() const { return counters_; }

 private:
  // Pipeline thread: health, the robots, the map and trajectory downloads.
  HttpResponse StateRoutes(const HttpRequest& request, const ApiCall& call);

  const Deps deps_;
  ApiCounters counters_;
  PlanningMapCache planning_map_;
  AlarmsApi alarms_;
  GasMapsApi gas_maps_;
  SensorsApi sensors_;
  CommandsApi commands_;
  RobotsApi robots_;
  MissionsApi missions_;
  Site3dApi site3d_;
  ApiRouter router_;  // Last: it calls the handlers above.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_API_SERVICE_H_
