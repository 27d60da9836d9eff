// canary-station: the operator control station. Parses the configuration,
// opens the database, starts the pipeline and the HTTP/WebSocket listener,
// and shuts down gracefully on SIGINT/SIGTERM.
#include <pwd.h>
#include <termios.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <csignal>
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
#include "server/auth/auth_service.h"
#include "server/auth/password.h"
#include "server/net/listener.h"
#include "server/net/tls.h"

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

// Who runs this command, for the audit log.
server::Actor CliActor() {
  const passwd* pw = getpwuid(geteuid());
  return {std::string("cli:") + (pw != nullptr ? pw->pw_name : "?"), ""};
}

Time WallNow() {
  return std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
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
  if (auto auth = server::AuthService::Open(db_path, {}, now); auth) {
    (*auth)->Audit(CliActor(), action == "add" ? "robot_add" : "robot_rotate",
                   id, "ok", kind, now);
  }
  std::cerr << "robot " << id << " (" << kind << ") "
            << (action == "add" ? "provisioned" : "has a new token") << " in "
            << db_path
            << ". Its token follows; it is shown only this once (the "
               "station keeps only its hash):\n";
  std::cout << *token << "\n";
  return 0;
}

// Reads a password from stdin: twice without echo on a terminal, one line
// otherwise (so scripts can pipe it). Never from the command line, where
// every user on the machine could read it in the process list.
std::optional<std::string> ReadPassword() {
  const bool tty = isatty(STDIN_FILENO) != 0;
  termios old_mode{};
  const auto read_line = [&](const char* prompt) -> std::optional<std::string> {
    if (tty) {
      std::cerr << prompt << std::flush;
      tcgetattr(STDIN_FILENO, &old_mode);
      termios silent = old_mode;
      silent.c_lflag &= ~static_cast<tcflag_t>(ECHO);
      tcsetattr(STDIN_FILENO, TCSANOW, &silent);
    }
    std::string line;
    const bool ok = static_cast<bool>(std::getline(std::cin, line));
    if (tty) {
      tcsetattr(STDIN_FILENO, TCSANOW, &old_mode);
      std::cerr << "\n";
    }
    if (!ok) return std::nullopt;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  };
  auto first = read_line("password: ");
  if (!first || !tty) return first;
  auto second = read_line("again: ");
  if (!second || *second != *first) {
    std::cerr << "canary-station: the passwords differ\n";
    return std::nullopt;
  }
  return first;
}

// 20 characters from a 32-letter alphabet without look-alikes: 100 bits.
std::optional<std::string> GeneratePassword() {
  auto token = security::GenerateToken();
  if (!token) return std::nullopt;
  static constexpr char kAlphabet[] = "abcdefghjkmnpqrstuvwxyz23456789AB";
  std::string out;
  for (std::size_t i = 0; i + 1 < token->size() && out.size() < 20; i += 2) {
    const int byte = std::stoi(token->substr(i, 2), nullptr, 16);
    out += kAlphabet[byte % 32];
  }
  return out;
}

// canary-station users add|set|list ...: operator accounts, for the first
// admin and for recovery when nobody can log in.
int UsersCommand(const std::vector<std::string>& args) {
  std::string action, name, role_name,
      db_path = server::StationConfig{}.db_path;
  bool generate = false, disable = false, enable = false, unlock = false,
       set_password = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if ((a == "--role" || a == "--db") && i + 1 < args.size()) {
      (a == "--role" ? role_name : db_path) = args[++i];
    } else if (a == "--generate") {
      generate = true;
    } else if (a == "--disable") {
      disable = true;
    } else if (a == "--enable") {
      enable = true;
    } else if (a == "--unlock") {
      unlock = true;
    } else if (a == "--password") {
      set_password = true;
    } else if (action.empty()) {
      action = a;
    } else if (name.empty()) {
      name = a;
    } else {
      std::cerr << "canary-station users: unexpected '" << a << "'\n";
      return 2;
    }
  }
  const auto role = server::ParseRole(role_name);
  const bool ok_usage =
      (action == "list" && name.empty()) ||
      (action == "add" && server::IsValidUserName(name) && role) ||
      (action == "set" && server::IsValidUserName(name) &&
       (role_name.empty() || role) && !(disable && enable));
  if (!ok_usage) {
    std::cerr << "usage: canary-station users add NAME --role "
                 "viewer|operator|admin [--generate] [--db PATH]\n"
                 "       canary-station users set NAME [--role R] "
                 "[--disable|--enable] [--unlock] [--password [--generate]] "
                 "[--db PATH]\n"
                 "       canary-station users list [--db PATH]\n"
                 "NAME: 1..32 of [A-Za-z0-9_.-]; passwords are read from "
                 "stdin\n";
    return 2;
  }
  if (auto store = OpenStore(db_path); !store) {
    std::cerr << "canary-station: cannot open database " << db_path << ": "
              << store.error().message << "\n";
    return 2;
  }
  auto auth = server::AuthService::Open(db_path, {}, WallNow());
  if (!auth) {
    std::cerr << "canary-station: " << auth.error().message << "\n";
    return 2;
  }
  const server::Actor actor = CliActor();
  if (action == "list") {
    auto users = (*auth)->ListUsers();
    if (!users) {
      std::cerr << "canary-station: " << users.error().message << "\n";
      return 1;
    }
    const Time now = WallNow();
    for (const auto& u : *users) {
      std::cout << u.name << "\t" << u.role << "\t"
                << (u.disabled ? "disabled" : "enabled")
                << (u.locked_until > now
                        ? "\tlocked until " + FormatIso8601(u.locked_until)
                        : "")
                << "\t"
                << (u.last_login == Time{}
                        ? "never logged in"
                        : "last login " + FormatIso8601(u.last_login))
                << "\n";
    }
    return 0;
  }
  std::optional<std::string> password;
  if (action == "add" || set_password) {
    password = generate ? GeneratePassword() : ReadPassword();
    if (!password) {
      std::cerr << "canary-station: no password given\n";
      return 2;
    }
  }
  Status status = OkStatus();
  if (action == "add") {
    status = (*auth)->CreateUser(name, *role, *password, actor, WallNow());
  } else {
    server::UserChange change;
    change.role = role;
    if (disable || enable) change.disabled = disable;
    change.unlock = unlock;
    change.password = password;
    status = (*auth)->ChangeUser(name, change, actor, WallNow());
  }
  if (!status) {
    std::cerr << "canary-station: " << status.error().message << "\n";
    return 1;
  }
  std::cerr << "account " << name << (action == "add" ? " created" : " changed")
            << " in " << db_path << "\n";
  if (generate && password) {
    std::cerr << "Its password follows; it is shown only this once:\n";
    std::cout << *password << "\n";
  }
  return 0;
}

int Run(const server::StationConfig& config) {
  // A file-size limit or quota would kill the station with SIGXFSZ in the
  // middle of a write; ignored, the write fails and the database reports it
  // (shown as storage failing, alarms held), like a full disk.
  std::signal(SIGXFSZ, SIG_IGN);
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
  const bool tls = !config.tls_cert_path.empty();
  if (!address.is_loopback() && !tls) {
    if (!config.allow_plain_remote) {
      CANARY_LOG(Error) << "refusing plain HTTP on " << config.listen_host
                        << ": passwords and robot tokens would cross the "
                           "network in clear. Give --tls-cert/--tls-key (or "
                           "--tls-self-signed), or --allow-plain-remote on a "
                           "network you trust";
      return 2;
    }
    CANARY_LOG(Warning) << "plain HTTP on " << config.listen_host
                        << " (--allow-plain-remote): passwords and tokens "
                           "cross the network in clear";
  }
  server::AuthOptions auth_options;
  auth_options.session_ttl_s = config.session_hours * 3600;
  auth_options.secure_cookies = tls;
  auto auth =
      server::AuthService::Open(config.db_path, auth_options, WallNow());
  if (!auth) {
    CANARY_LOG(Error) << "cannot open the accounts in " << config.db_path
                      << ": " << auth.error().message;
    return 2;
  }
  if (auto users = (*auth)->ListUsers(); users && users->empty()) {
    CANARY_LOG(Warning) << "no operator accounts yet: nobody can log in. "
                           "Create the first admin with: canary-station "
                           "users add NAME --role admin --db "
                        << config.db_path;
  }

  net::io_context ioc(config.network_threads);
  auto station = std::make_shared<server::Station>(
      config, std::move(store.value()), std::move(frame.value()),
      std::move(auth.value()));
  auto context = std::make_shared<server::HttpContext>();
  context->web_root = web_dir;
  context->app = station;
  context->limits.read_timeout_s = config.http_read_timeout_s;
  context->connections = std::make_shared<server::ConnectionLimit>(
      config.max_connections_per_address);
  station->ShowConnectionLimit(context->connections);
  station->ShowHttpCounters(context->counters);
  if (tls) {
    if (config.tls_self_signed &&
        !std::filesystem::exists(config.tls_cert_path)) {
      std::vector<std::string> hosts = {"localhost", "127.0.0.1"};
      if (config.listen_host != "0.0.0.0" && config.listen_host != "::" &&
          config.listen_host != "127.0.0.1")
        hosts.push_back(config.listen_host);
      char hostname[256] = {};
      if (gethostname(hostname, sizeof(hostname) - 1) == 0 && hostname[0])
        hosts.insert(hosts.begin(), hostname);
      if (auto s = server::CreateSelfSignedCertificate(
              config.tls_cert_path, config.tls_key_path, hosts);
          !s) {
        CANARY_LOG(Error) << "cannot create a self-signed certificate: "
                          << s.error().message;
        return 2;
      }
      CANARY_LOG(Info) << "created a self-signed certificate "
                       << config.tls_cert_path << " (key "
                       << config.tls_key_path << ")";
    }
    auto tls_context =
        server::MakeTlsContext(config.tls_cert_path, config.tls_key_path);
    if (!tls_context) {
      CANARY_LOG(Error) << tls_context.error().message;
      return 2;
    }
    context->tls = std::move(tls_context.value());
    if (auto fp = server::CertificateFingerprint(config.tls_cert_path)) {
      CANARY_LOG(Info) << "TLS certificate SHA-256 fingerprint " << *fp
                       << " (compare it with what browsers and robots see)";
    }
  }
  auto listener =
      server::Listener::Create(ioc, {address, config.listen_port}, context);
  if (!listener) {
    CANARY_LOG(Error) << listener.error().message;
    return 2;
  }
  const unsigned short port = listener.value()->port();
  station->Start();
  listener.value()->Run();
  CANARY_LOG(Info) << "canary-station " << CANARY_VERSION << " listening on "
                   << (tls ? "https://" : "http://") << config.listen_host
                   << ":" << port << "/ (robots: " << (tls ? "wss://" : "ws://")
                   << config.listen_host << ":" << port << "/robot)";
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
    if (argc >= 2 && std::string(argv[1]) == "users")
      return UsersCommand(std::vector<std::string>(argv + 2, argv + argc));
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
