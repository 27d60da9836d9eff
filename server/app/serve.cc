// canary-station serving: the database, the accounts, the station, TLS, the
// listener, the network threads, and the graceful shutdown on SIGINT or
// SIGTERM.
#include <sys/resource.h>

#include <algorithm>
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
#include "server/app/commands.h"
#include "server/app/station.h"
#include "server/auth/auth_service.h"
#include "server/auth/password.h"
#include "server/net/listener.h"
#include "server/net/tls.h"

namespace canary::server {

namespace net = boost::asio;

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

}  // namespace

// Creates the database's folder if needed and opens it.
Result<storage::StationStore> OpenStationStore(const std::string& db_path) {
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

Time WallNow() {
  return std::chrono::time_point_cast<std::chrono::nanoseconds>(
      std::chrono::system_clock::now());
}

int ServeCommand(const StationConfig& config) {
  // A file-size limit or quota would kill the station with SIGXFSZ in the
  // middle of a write; ignored, the write fails and the database reports it
  // (shown as storage failing, alarms held), like a full disk.
  std::signal(SIGXFSZ, SIG_IGN);
  auto frame = geo::LocalFrame::Create(config.site);
  if (!frame) {
    CANARY_LOG(Error) << frame.error().message;
    return 2;
  }
  auto store = OpenStationStore(config.db_path);
  if (!store) {
    CANARY_LOG(Error) << "cannot open database " << config.db_path << ": "
                      << store.error().message;
    return 2;
  }
  CANARY_LOG(Info) << "database " << config.db_path << " (schema v"
                   << storage::kSchemaVersion << ")";
  if (!store->read_only().empty()) {
    CANARY_LOG(Error) << "DATABASE READ-ONLY: " << config.db_path
                      << " cannot be written (" << store->read_only()
                      << "). The station runs: alarms are shown but not "
                         "stored, robots keep them until they are (their "
                         "acknowledgements are held). Make the disk writable "
                         "and restart the station";
  }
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
  if (const auto& lists = server::LoadedPasswordLists();
      !lists.missing.empty()) {
    std::string files;
    for (const auto& f : lists.missing) files += " " + f;
    CANARY_LOG(Warning) << "password lists missing (scripts/setup installs "
                           "john-data and cracklib-runtime):"
                        << files << "; new passwords are checked against only "
                        << lists.entries << " entries";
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
  int max_connections = config.max_connections;
  if (max_connections == 0) {
    rlimit files{};
    const rlim_t soft =
        getrlimit(RLIMIT_NOFILE, &files) == 0 ? files.rlim_cur : 1024;
    max_connections = static_cast<int>(
        std::clamp<rlim_t>(soft == RLIM_INFINITY ? 16384 : soft / 2, 16, 8192));
  }
  CANARY_LOG(Info) << "HTTP connections: at most " << max_connections
                   << " in all, " << config.max_connections_per_address
                   << " per address";
  context->connections = std::make_shared<server::ConnectionLimit>(
      config.max_connections_per_address, max_connections);
  station->ShowNetCounters(context->connections, context->counters);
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
    std::ofstream out(tmp);
    out << port << "\n";
    out.close();
    std::error_code fs_ec;
    if (out) std::filesystem::rename(tmp, config.port_file, fs_ec);
    if (!out || fs_ec) {
      std::filesystem::remove(tmp, fs_ec);
      CANARY_LOG(Error) << "cannot write the port to " << config.port_file
                        << " (the disk refuses writes?)";
    }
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

}  // namespace canary::server
