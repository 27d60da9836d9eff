// /api/commands and POST /api/robots/{id}/commands: the commands on record
// (newest first, per robot or all), and an operator's command to a robot,
// checked and handed to whoever issues it (the station records it before it
// is sent, server/core/command_tracker.h). Pipeline thread.
#ifndef CANARY_SERVER_API_COMMANDS_API_H_
#define CANARY_SERVER_API_COMMANDS_API_H_

#include <functional>
#include <string>

#include "common/result.h"
#include "robot-link/protocol/messages.h"
#include "server/api/alarms_api.h"
#include "server/api/api_call.h"
#include "server/auth/auth_service.h"
#include "server/core/storage_health.h"
#include "server/net/http_message.h"
#include "storage/station_store.h"

namespace canary::server {

class CommandsApi {
 public:
  struct Deps {
    storage::StationStore* store = nullptr;
    StorageHealth* health = nullptr;
    // Whether 'robot' has connected since the station started.
    std::function<bool(const std::string& robot)> known;
    // Records, sends and shows 'args' to 'robot' on behalf of 'actor'.
    // Errors: "robot_not_connected" (409), anything else (the database)
    // 503.
    std::function<Result<storage::CommandRecord>(
        const std::string& robot, const robot_link::CommandArgs& args,
        const Actor& actor)>
        issue;
  };
  explicit CommandsApi(Deps deps) : deps_(std::move(deps)) {}

  // GET /api/commands?robot=ID&limit=1..1000 (default 100).
  HttpResponse List(const HttpRequest& request);
  // POST /api/robots/{id}/commands {"command": NAME, "args": {...}}: 404
  // for a robot never seen, the arguments checked as the robot link's
  // codec checks them (400 with its error), 202 with the command as
  // recorded.
  HttpResponse Post(const HttpRequest& request, const ApiCall& call);

 private:
  const Deps deps_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_COMMANDS_API_H_
