// Mission control's API: POST /api/plan (a route to preview and confirm),
// POST /api/robots/{id}/goal (by a confirmed plan, or a position: a preview
// without "confirm", dispatched with it), POST /api/robots/{id}/explore,
// GET /api/missions (docs/api.md). Pipeline thread; planning itself runs
// on the PlanningWorker and answers later through 'respond'.
#ifndef CANARY_SERVER_API_MISSIONS_API_H_
#define CANARY_SERVER_API_MISSIONS_API_H_

#include <functional>
#include <optional>
#include <string>

#include "common/result.h"
#include "mapping/planning/path_planner.h"
#include "server/api/answer.h"
#include "server/api/api_call.h"
#include "server/core/clock.h"
#include "server/core/gas_sensors.h"
#include "server/core/mission.h"
#include "server/core/mission_control.h"
#include "server/net/http_message.h"

namespace canary::server {

class MissionsApi {
 public:
  struct Deps {
    MissionControl* missions = nullptr;
    const MissionOptions* options = nullptr;  // The configured defaults.
    // A mission that would drive a robot waits for its gas sensors to be
    // trustworthy, when the station is set so.
    const GasSensors* sensors = nullptr;
    const Clock* clock = nullptr;
    // The robot as mission control sees it; none for one never seen.
    std::function<std::optional<MissionRobot>(const std::string& robot)> robot;
    // The gas map to keep out of, rendered now ("bad_field" without one).
    std::function<Result<mapping::GasAvoidance>(const GasAvoidanceRequest&)>
        gas_avoidance;
  };
  // Everything in 'deps' outlives the API.
  explicit MissionsApi(Deps deps) : deps_(std::move(deps)) {}

  // GET /api/missions.
  HttpResponse List(const HttpRequest& request) const;
  // /api/plan, /api/robots/{id}/goal, /api/robots/{id}/explore: answered
  // through 'respond', now (a refusal, a started exploration, a dispatched
  // plan) or when the planner has answered.
  void Handle(const HttpRequest& request, const ApiCall& call, Respond respond);

 private:
  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_MISSIONS_API_H_
