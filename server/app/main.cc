// canary-station: the operator control station. Parses the configuration,
// opens the database, starts the pipeline and the HTTP/WebSocket listener,
// and shuts down gracefully on SIGINT/SIGTERM.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>
#include <vector>

#include "common/logging.h"
#include "common/security/token.h"
#include "robot-link/protocol/codec.h"
#include "server/app/config.h"
#include "server/app/station.h"
#include "server/net/listener.h"

namespace net = boost::asio;
using namespace canary;

namespace {

// Handlers report errors as values; should one throw anyway (out of memory),
// log it and keep serving rather than unwind through the io_context.
void RunLoop(net::io_context& ioc) {
  while (true) {
    try {
      ioc.run();
      return;
    } catch (const std::exception& e) {
      CANARY_LOG(Error) << "network handler failed: " << e.what();
    }
  }
}

// Creates the database's folder if needed and opens it.
Result<storage::StationStore> OpenStore(const std::string& db_path) {
  if (db_path != ":memory:") {
    const auto parent = std::filesystem::path(db_path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec) {
      return MakeError(
          "io_error", "cannot create " + parent.string() + ": " + ec.message());
    }
  }
  return storage::StationStore::Open(db_path);
}

// canary-station robots add|rotate|list ...: the robot registry. The token
// goes to stdout alone (so scripts can capture it), everything else to
// stderr.
int RobotsCommand(const std::vector<std::string>& args) {
  std::string action, id, kind, db_path = server::StationConfig{}.db_path;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if ((a == "--kind" || a == "--db") && i + 1 < args.size()) {
      (a == "--kind" ? kind : db_path) = args[++i];
    } else if (action.empty()) {
      action = a;
    } else if (id.empty()) {
      id = a;
    } else {
      std::cerr << "canary-station robots: unexpected '" << a << "'\n";
      return 2;
    }
  }
  const bool needs_id = action == "add" || action == "rotate";
  if ((action != "add" && action != "rotate" && action != "list") ||
      (needs_id && !robot_link::IsValidRobotId(id)) ||
      (action == "add" && kind != "ugv" && kind != "uav")) {
    std::cerr << "usage: canary-station robots add ID --kind ugv|uav [--db "
                 "PATH]\n       canary-station robots rotate ID [--db PATH]\n"
                 "       canary-station robots list [--db PATH]\n"
                 "ID: 1..32 of [A-Za-z0-9_-]\n";
    return 2;
  }
  auto store = OpenStore(db_path);
  if (!store) {
    std::cerr << "canary-station: cannot open database " << db_path << ": "
              << store.error().message << "\n";
    return 2;
  }
  if (action == "list") {
    auto robots = store->ListRobots();
    if (!robots) {
      std::cerr << "canary-station: " << robots.error().message << "\n";
      return 1;
    }
    for (const auto& r : *robots) {
      std::cout << r.id << "\t" << r.kind << "\t"
                << (r.token_sha256.empty()
                        ? "not provisioned"
                        : "provisioned " + FormatIso8601(r.provisioned))
                << "\t"
                << (r.last_seen == Time{}
                        ? "never connected"
                        : "last seen " + FormatIso8601(r.last_seen))
                << "\n";
    }
    return 0;
  }
  if (action == "rotate") {
    auto existing = store->FindRobot(id);
    if (!existing || !existing->has_value()) {
      std::cerr << "canary-station: robot '" << id << "' is unknown\n";
      return 1;
    }
    kind = (*existing)->kind;
  }
  auto token = security::GenerateToken();
  if (!token) {
    std::cerr << "canary-station: " << token.error().message << "\n";
    return 1;
  }
  const Time now = std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
  if (auto s = store->ProvisionRobot(id, kind, security::Sha256Hex(*token), now,
                                     action == "rotate");
      !s) {
    std::cerr << "canary-station: " << s.error().message << "\n";
    return 1;
  }
  std::cerr << "robot " << id << " (" << kind << ") "
            << (action == "add" ? "provisioned" : "has a new token") << " in "
            << db_path
            << ". Its token follows; it is shown only this once (the "
               "station keeps only its hash):\n";
  std::cout << *token << "\n";
  return 0;
}

int Run(const server::StationConfig& config) {
  auto frame = geo::LocalFrame::Create(config.site);
  if (!frame) {
    CANARY_LOG(Error) << frame.error().message;
    return 2;
  }
  auto store = OpenStore(config.db_path);
  if (!store) {
    CANARY_LOG(Error) << "cannot open database " << config.db_path << ": "
                      << store.error().message;
    return 2;
  }
  CANARY_LOG(Info) << "database " << config.db_path << " (schema v"
                   << storage::kSchemaVersion << ")";
  const std::string web_dir =
      config.web_dir.empty() ? CANARY_DEFAULT_WEB_DIR : config.web_dir;
  if (!std::filesystem::exists(std::filesystem::path(web_dir) / "index.html")) {
    CANARY_LOG(Warning) << "no index.html in " << web_dir
                        << ": the dashboard will 404";
  }

  boost::system::error_code ec;
  const auto address = net::ip::make_address(config.listen_host, ec);
  if (ec) {
    CANARY_LOG(Error) << "bad listen address '" << config.listen_host
                      << "': " << ec.message();
    return 2;
  }
  if (!address.is_loopback()) {
    CANARY_LOG(Warning) << "listening on " << config.listen_host
                        << " without TLS or accounts: anyone on that network "
                           "can see the station";
  }

  net::io_context ioc(config.network_threads);
  auto station = std::make_shared<server::Station>(
      config, std::move(store.value()), std::move(frame.value()));
  auto context = std::make_shared<server::HttpContext>();
  context->web_root = web_dir;
  context->app = station;
  auto listener =
      server::Listener::Create(ioc, {address, config.listen_port}, context);
  if (!listener) {
    CANARY_LOG(Error) << listener.error().message;
    return 2;
  }
  const unsigned short port = listener.value()->port();
  station->Start();
  listener.value()->Run();
  CANARY_LOG(Info) << "canary-station " << CANARY_VERSION
                   << " listening on http://" << config.listen_host << ":"
                   << port << "/ (robots: ws://" << config.listen_host << ":"
                   << port << "/robot)";
  if (!config.port_file.empty()) {
    // Written to a temporary name and renamed, so a reader never sees half.
    const std::string tmp = config.port_file + ".tmp";
    std::ofstream(tmp) << port << "\n";
    std::error_code fs_ec;
    std::filesystem::rename(tmp, config.port_file, fs_ec);
    if (fs_ec)
      CANARY_LOG(Error) << "cannot write " << config.port_file << ": "
                        << fs_ec.message();
  }

  net::signal_set signals(ioc, SIGINT, SIGTERM);
  net::steady_timer grace(ioc);
  const auto deadline =
      std::make_shared<std::chrono::steady_clock::time_point>();
  std::function<void()> wait_for_close = [&] {
    if (station->open_websockets() == 0 ||
        std::chrono::steady_clock::now() > *deadline) {
      ioc.stop();
      return;
    }
    grace.expires_after(std::chrono::milliseconds(20));
    grace.async_wait([&](boost::system::error_code) { wait_for_close(); });
  };
  signals.async_wait([&](boost::system::error_code e, int signal) {
    if (e) return;
    CANARY_LOG(Info) << "signal " << signal << ": stopping";
    listener.value()->Stop();
    station->BeginShutdown();
    *deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    wait_for_close();
  });

  std::vector<std::thread> threads;
  for (int i = 1; i < config.network_threads; ++i)
    threads.emplace_back([&] { RunLoop(ioc); });
  RunLoop(ioc);
  for (auto& t : threads) t.join();
  station->Stop();
  CANARY_LOG(Info) << "stopped";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc >= 2 && std::string(argv[1]) == "robots")
      return RobotsCommand(std::vector<std::string>(argv + 2, argv + argc));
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
    return Run(parsed->config);
  } catch (const std::exception& e) {
    std::cerr << "canary-station: fatal: " << e.what() << "\n";
    return 1;
  }
}
