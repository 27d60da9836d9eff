// canary-station robots ... and users ...: the robot registry and the
// operator accounts from the command line (the first admin, and recovery
// when nobody can log in). Secrets go to stdout alone, so scripts can
// capture them; everything else goes to stderr.
#include <pwd.h>
#include <termios.h>
#include <unistd.h>

#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "common/logging.h"
#include "common/security/token.h"
#include "robot-link/protocol/codec.h"
#include "server/app/commands.h"
#include "server/auth/auth_service.h"
#include "server/auth/password.h"

namespace canary::server {

namespace {

// Who runs this command, for the audit log.
server::Actor CliActor() {
  const passwd* pw = getpwuid(geteuid());
  return {std::string("cli:") + (pw != nullptr ? pw->pw_name : "?"), ""};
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

}  // namespace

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
  auto store = OpenStationStore(db_path);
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
  if (auto store = OpenStationStore(db_path); !store) {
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

}  // namespace canary::server
