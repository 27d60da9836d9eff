// canary-station's subcommands, which main.cc picks from the command line:
// serving (the station itself), and the robot registry and the operator
// accounts kept from the command line. Each returns the process's exit
// status; they run at start-up, where exceptions may still end the process.
#ifndef CANARY_SERVER_APP_COMMANDS_H_
#define CANARY_SERVER_APP_COMMANDS_H_

#include <string>
#include <vector>

#include "common/result.h"
#include "common/time.h"
#include "server/app/config.h"
#include "storage/station_store.h"

namespace canary::server {

// Runs the station on 'config' until SIGINT or SIGTERM, then shuts down
// gracefully (serve.cc).
int ServeCommand(const StationConfig& config);
// canary-station robots add|rotate|list ... (admin_commands.cc).
int RobotsCommand(const std::vector<std::string>& args);
// canary-station users add|set|list ... (admin_commands.cc).
int UsersCommand(const std::vector<std::string>& args);

// The station's database at 'db_path', its folder created if needed.
Result<storage::StationStore> OpenStationStore(const std::string& db_path);
// The wall clock, UTC.
Time WallNow();

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_COMMANDS_H_
