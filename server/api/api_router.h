// Every /api/ request, from the HTTP session to its handler: admitted first
// (api_gate.h: session, role with an audit entry, origin, CSRF token; a
// refusal is the answer), then answered on the thread that owns what it
// reads. Logins and account changes run on the accounts worker (Argon2id:
// ~0.1 s and 64 MiB each), at most kMaxPendingAccountCalls waiting, then
// 503; what is immutable or thread-safe (the planning map, the 3D routes)
// on the calling network thread; everything else on the pipeline thread.
// An exception while answering becomes a 500 (answer.h). Thread-safe.
#ifndef CANARY_SERVER_API_API_ROUTER_H_
#define CANARY_SERVER_API_API_ROUTER_H_

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <functional>
#include <optional>
#include <string>

#include "server/api/alarms_api.h"
#include "server/api/answer.h"
#include "server/api/api_call.h"
#include "server/api/commands_api.h"
#include "server/api/gas_maps_api.h"
#include "server/api/missions_api.h"
#include "server/api/robots_api.h"
#include "server/api/sensors_api.h"
#include "server/api/site_3d_api.h"
#include "server/auth/auth_service.h"
#include "server/core/clock.h"
#include "server/net/http_message.h"

namespace canary::server {

class ApiRouter {
 public:
  // The handlers, each called on its thread (see above). A null one is a
  // part the caller has not wired: its routes answer 500.
  struct Handlers {
    AlarmsApi* alarms = nullptr;
    GasMapsApi* gas_maps = nullptr;
    SensorsApi* sensors = nullptr;
    CommandsApi* commands = nullptr;
    RobotsApi* robots = nullptr;
    MissionsApi* missions = nullptr;
    Site3dApi* site3d = nullptr;  // Any thread; relocalisation: pipeline.
    // Any thread: GET /api/planning/map.
    std::function<HttpResponse(const HttpRequest&)> planning_map;
    // Pipeline thread: the routes of the station's own state (health, the
    // robots, the map and trajectory downloads).
    std::function<HttpResponse(const HttpRequest&, const ApiCall&)> station;
  };
  struct Deps {
    AuthService* auth = nullptr;
    const Clock* clock = nullptr;
    bool tls = false;  // The port serves TLS (origins must be https).
    boost::asio::io_context* pipeline = nullptr;
    boost::asio::io_context* accounts = nullptr;
    Handlers handlers;
  };
  static constexpr int kMaxPendingAccountCalls = 16;

  // Everything in 'deps' outlives the router.
  explicit ApiRouter(Deps deps) : deps_(std::move(deps)) {}

  // Answers through 'respond', once, on whichever thread answers.
  void Handle(const HttpRequest& request, const std::string& remote,
              Respond respond);
  // A dashboard file: nullopt to serve it, else the answer (the login page
  // for a page without a session).
  std::optional<HttpResponse> CheckFileAccess(const HttpRequest& request) const;

  int pending_account_calls() const { return pending_account_calls_.load(); }

 private:
  // The pipeline's routes.
  HttpResponse OnPipeline(const HttpRequest& request, const ApiCall& call);
  using Work = std::function<void(const HttpRequest&, const Respond&)>;
  // Posts 'work' to 'where' with its own copy of 'request', answering 500
  // if it throws.
  void Post(boost::asio::io_context& where, const char* what,
            const HttpRequest& request, Respond respond, Work work);

  const Deps deps_;
  std::atomic<int> pending_account_calls_{0};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_API_ROUTER_H_
