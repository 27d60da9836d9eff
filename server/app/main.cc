// canary-station: the operator control station. Parses the command line and
// runs the subcommand it names (server/app/commands.h): the station itself,
// or the robot registry and operator accounts.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "common/logging.h"
#include "server/app/commands.h"
#include "server/app/config.h"

using namespace canary;

int main(int argc, char** argv) {
  try {
    if (argc >= 2 && std::string(argv[1]) == "robots")
      return server::RobotsCommand(
          std::vector<std::string>(argv + 2, argv + argc));
    if (argc >= 2 && std::string(argv[1]) == "users")
      return server::UsersCommand(
          std::vector<std::string>(argv + 2, argv + argc));
    auto parsed = server::ParseCommandLine(argc, argv);
    if (!parsed) {
      std::cerr << "canary-station: " << parsed.error().message << "\n";
      return 2;
    }
    if (parsed->action == server::CliAction::kHelp) {
      std::cout << server::UsageText();
      return 0;
    }
    if (parsed->action == server::CliAction::kVersion) {
      std::cout << "canary-station " << CANARY_VERSION << "\n";
      return 0;
    }
    if (parsed->config.verbose) SetMinLogLevel(LogLevel::kDebug);
    return server::ServeCommand(parsed->config);
  } catch (const std::exception& e) {
    std::cerr << "canary-station: fatal: " << e.what() << "\n";
    return 1;
  }
}
