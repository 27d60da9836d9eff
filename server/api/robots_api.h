// POST /api/robots: provisioning a robot (its id, kind and a new token,
// shown this once; the station keeps only the token's hash) or giving a
// provisioned one a new token. Admins only (the route table says so).
// Pipeline thread (the station's database connection).
#ifndef CANARY_SERVER_API_ROBOTS_API_H_
#define CANARY_SERVER_API_ROBOTS_API_H_

#include "server/api/api_call.h"
#include "server/auth/auth_service.h"
#include "server/core/clock.h"
#include "server/net/http_message.h"
#include "storage/station_store.h"

namespace canary::server {

class RobotsApi {
 public:
  struct Deps {
    storage::StationStore* store = nullptr;
    AuthService* auth = nullptr;  // Provisioning is audited.
    const Clock* clock = nullptr;
  };
  explicit RobotsApi(Deps deps) : deps_(deps) {}

  // {"id": ID, "kind": "ugv"|"uav"}: 201 with the token; {"id": ID,
  // "rotate": true}: 200 with a new token, the old one refused from now.
  // 400 "bad_request", "bad_robot_id", "bad_kind"; 404 rotating an unknown
  // robot; 409 "exists".
  HttpResponse Provision(const HttpRequest& request, const ApiCall& call);

 private:
  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ROBOTS_API_H_
