#include "tests/support/station_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/beast/http.hpp>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace canary::testing {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

std::mutex credentials_mutex;
std::map<unsigned short, Credentials>& CredentialsByPort() {
  static std::map<unsigned short, Credentials> m;
  return m;
}

std::optional<Credentials> Resolve(unsigned short port, const As& as) {
  if (as.anonymous) return std::nullopt;
  if (as.credentials) return as.credentials;
  return DefaultCredentials(port);
}

}  // namespace

void SetDefaultCredentials(unsigned short port,
                           std::optional<Credentials> credentials) {
  std::lock_guard<std::mutex> lock(credentials_mutex);
  if (credentials) {
    CredentialsByPort()[port] = *credentials;
  } else {
    CredentialsByPort().erase(port);
  }
}

std::optional<Credentials> DefaultCredentials(unsigned short port) {
  std::lock_guard<std::mutex> lock(credentials_mutex);
  const auto it = CredentialsByPort().find(port);
  if (it == CredentialsByPort().end()) return std::nullopt;
  return it->second;
}

std::string BinDir() {
  const char* dir = std::getenv("CANARY_BIN_DIR");
  return dir != nullptr ? dir : CANARY_TEST_BIN_DIR;
}

std::string DatasetPath(const std::string& relative) {
  const char* src = std::getenv("CANARY_SOURCE_DIR");
  return std::string(src != nullptr ? src : CANARY_TEST_SOURCE_DIR) +
         "/../shared/datasets/" + relative;
}

ChildProcess::ChildProcess(const std::string& program,
                           const std::vector<std::string>& args,
                           const std::string& log_path, bool relay_log) {
  std::vector<std::string> argv_storage = {program};
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  int pipe_fds[2] = {-1, -1};
  if (relay_log && pipe2(pipe_fds, O_CLOEXEC) != 0)
    throw std::runtime_error("pipe failed");
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    const int fd =
        relay_log ? pipe_fds[1]
                  : open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    std::vector<char*> argv;
    for (auto& a : argv_storage) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  if (relay_log) {
    close(pipe_fds[1]);
    // Ends when every writer (the child) has gone.
    relay_ = std::thread([in = pipe_fds[0], log_path] {
      const int out =
          open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      char buf[4096];
      ssize_t n;
      while ((n = read(in, buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR))
        if (n > 0 && out >= 0 && write(out, buf, n) < 0) break;
      if (out >= 0) close(out);
      close(in);
    });
  }
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !reaped_) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  if (relay_.joinable()) relay_.join();
}

void ChildProcess::Signal(int signal) {
  if (pid_ > 0 && !reaped_) kill(pid_, signal);
}

std::optional<int> ChildProcess::Wait(double timeout_s) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (true) {
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      reaped_ = true;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    if (std::chrono::steady_clock::now() > deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

StationProcess::StationProcess(const std::vector<std::string>& extra_args,
                               bool relay_log) {
  std::random_device rd;
  dir_ = std::filesystem::temp_directory_path() /
         ("canary-it-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(dir_);
  args_ = {"--listen", "127.0.0.1:0", "--port-file", (dir_ / "port").string(),
           "--db",     db_path()};
  args_.insert(args_.end(), extra_args.begin(), extra_args.end());
  Start({}, relay_log, /*create_admin=*/true);
}

void StationProcess::Start(const std::vector<std::string>& wrapper,
                           bool relay_log, bool create_admin) {
  const auto port_file = dir_ / "port";
  std::filesystem::remove(port_file);
  const std::size_t log_before = log().size();  // A restart appends.
  const std::string station = BinDir() + "/canary-station";
  if (wrapper.empty()) {
    process_ = std::make_unique<ChildProcess>(
        station, args_, (dir_ / "station.log").string(), relay_log);
  } else {
    std::vector<std::string> args(wrapper.begin() + 1, wrapper.end());
    args.push_back(station);
    args.insert(args.end(), args_.begin(), args_.end());
    process_ = std::make_unique<ChildProcess>(
        wrapper.front(), args, (dir_ / "station.log").string(), true);
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(port_file);
    int port = 0;
    if (!(in >> port)) {
      // A station that cannot write files (a file-size limit of 0) cannot
      // write the port file either: its log says the port.
      const std::string text = log();
      const std::string mark = "listening on http://127.0.0.1:";
      if (const auto at = text.find(mark, log_before); at != std::string::npos)
        port = std::atoi(text.c_str() + at + mark.size());
    }
    if (port > 0) {
      port_ = static_cast<unsigned short>(port);
      if (create_admin) AddUser(kAdminName, "admin", kAdminPassword);
      auto admin = Login(kAdminName, kAdminPassword);
      if (!admin)
        throw std::runtime_error("cannot log in the test admin; log:\n" +
                                 log());
      SetDefaultCredentials(port_, admin);
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  throw std::runtime_error("canary-station did not start; log:\n" + log());
}

void StationProcess::Restart(const std::vector<std::string>& wrapper) {
  // The same port, so that the robots find it again.
  args_[1] = "127.0.0.1:" + std::to_string(port_);
  if (port_ != 0) SetDefaultCredentials(port_, std::nullopt);
  process_->Signal(SIGTERM);
  process_->Wait(15);
  process_.reset();
  port_ = 0;
  Start(wrapper, false, /*create_admin=*/false);
}

StationProcess::~StationProcess() {
  if (port_ != 0) SetDefaultCredentials(port_, std::nullopt);
  process_.reset();
  std::error_code ec;
  if (std::getenv("CANARY_KEEP_TEST_DIRS") == nullptr)
    std::filesystem::remove_all(dir_, ec);
}

std::string StationProcess::log() const {
  std::ifstream in(dir_ / "station.log");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int StationProcess::RunSim(const std::vector<std::string>& args,
                           double timeout_s) {
  auto sim = StartSim(args);
  return sim->Wait(timeout_s).value_or(-1);
}

std::string StationProcess::Provision(const std::string& id,
                                      const std::string& kind) {
  if (auto it = tokens_.find(id); it != tokens_.end()) return it->second;
  std::filesystem::create_directories(token_dir());
  // Paths are our own temporary folders and ids are [A-Za-z0-9_-]: safe to
  // hand to the shell.
  std::string token;
  for (const char* action : {"add", "rotate"}) {
    const std::string cmd = BinDir() + "/canary-station robots " + action +
                            " " + id + " --kind " + kind + " --db " +
                            db_path() + " 2>>" +
                            (dir_ / "provision.log").string();
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (pipe == nullptr) throw std::runtime_error("popen failed");
    char buf[256];
    std::string out;
    while (std::fgets(buf, sizeof(buf), pipe) != nullptr) out += buf;
    const int status = ::pclose(pipe);
    while (!out.empty() && std::isspace(static_cast<unsigned char>(out.back())))
      out.pop_back();
    if (status == 0 && !out.empty()) {
      token = out;
      break;
    }
  }
  if (token.empty())
    throw std::runtime_error("cannot provision robot " + id + " (see " +
                             (dir_ / "provision.log").string() + ")");
  std::ofstream(token_dir() / (id + ".token")) << token << "\n";
  tokens_[id] = token;
  return token;
}

void StationProcess::AddUser(const std::string& name, const std::string& role,
                             const std::string& password) {
  // Names and roles are the tests' own [A-Za-z0-9_.-]: safe for the shell.
  const std::string cmd = BinDir() + "/canary-station users add " + name +
                          " --role " + role + " --db " + db_path() + " 2>>" +
                          (dir_ / "provision.log").string();
  FILE* pipe = ::popen(cmd.c_str(), "w");
  if (pipe == nullptr) throw std::runtime_error("popen failed");
  std::fputs((password + "\n").c_str(), pipe);
  if (::pclose(pipe) != 0) {
    throw std::runtime_error("cannot add user " + name + " (see " +
                             (dir_ / "provision.log").string() + ")");
  }
}

std::optional<Credentials> StationProcess::Login(const std::string& name,
                                                 const std::string& password) {
  const std::string body =
      R"({"name":")" + name + R"(","password":")" + password + R"("})";
  const HttpResult r =
      HttpCall(port_, "POST", "/api/login", body, As::Nobody());
  if (r.status != 200) return std::nullopt;
  const auto cookie = r.headers.find("set-cookie");
  const auto csrf_at = r.body.find("\"csrf_token\":\"");
  if (cookie == r.headers.end() || csrf_at == std::string::npos)
    return std::nullopt;
  const std::size_t start = csrf_at + 14;
  const std::size_t end = r.body.find('"', start);
  Credentials c;
  c.cookie = cookie->second.substr(0, cookie->second.find(';'));
  c.csrf_token = r.body.substr(start, end - start);
  return c;
}

std::unique_ptr<ChildProcess> StationProcess::StartSim(
    const std::vector<std::string>& args) {
  std::vector<std::string> all = {"--station",
                                  "ws://127.0.0.1:" + std::to_string(port_)};
  all.insert(all.end(), args.begin(), args.end());
  std::string robots = "ugv1";
  for (std::size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == "--robots") robots = args[i + 1];
  }
  for (std::size_t start = 0; start <= robots.size();) {
    const auto comma = robots.find(',', start);
    const std::string id = robots.substr(
        start, comma == std::string::npos ? std::string::npos : comma - start);
    // canary-sim flies ids that start with "uav" as UAVs.
    Provision(id, id.rfind("uav", 0) == 0 ? "uav" : "ugv");
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  all.push_back("--token-dir");
  all.push_back(token_dir().string());
  return std::make_unique<ChildProcess>(BinDir() + "/canary-sim", all,
                                        (dir_ / "sim.log").string());
}

HttpResult HttpCall(unsigned short port, const std::string& method,
                    const std::string& target, const std::string& body,
                    const As& as,
                    const std::map<std::string, std::string>& headers) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req;
  req.method_string(method);
  req.target(target);
  req.version(11);
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  if (const auto c = Resolve(port, as)) {
    req.set(http::field::cookie, c->cookie);
    if (as.send_csrf && method != "GET" && method != "HEAD")
      req.set("X-CSRF-Token", c->csrf_token);
  }
  if (!body.empty()) req.set(http::field::content_type, "application/json");
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  HttpResult out{static_cast<int>(res.result_int()),
                 std::string(res[http::field::content_type]),
                 res.body(),
                 {}};
  for (const auto& field : res) {
    std::string name(field.name_string());
    for (auto& ch : name)
      ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    out.headers[name] = std::string(field.value());
  }
  return out;
}

HttpResult HttpPost(unsigned short port, const std::string& target,
                    const std::string& body, const std::string& origin,
                    const As& as) {
  std::map<std::string, std::string> headers;
  if (!origin.empty()) headers["Origin"] = origin;
  return HttpCall(port, "POST", target, body, as, headers);
}

HttpResult HttpGet(unsigned short port, const std::string& target,
                   const As& as) {
  return HttpCall(port, "GET", target, "", as);
}

MapServerMap GetMapServerMap(unsigned short port) {
  MapServerMap map;
  map.pgm = HttpGet(port, "/api/maps/occupancy.pgm");
  map.yaml = HttpGet(port, "/api/maps/occupancy.yaml");
  if (map.pgm.status != 200 || map.yaml.status != 200) return map;
  const std::string& y = map.yaml.body;
  const auto resolution = y.find("resolution:");
  const auto origin = y.find("origin:");
  int header = 0;
  map.parsed = resolution != std::string::npos && origin != std::string::npos &&
               std::sscanf(y.c_str() + resolution, "resolution: %lf",
                           &map.resolution_m) == 1 &&
               std::sscanf(y.c_str() + origin, "origin: [%lf, %lf",
                           &map.origin_x_m, &map.origin_y_m) == 2 &&
               std::sscanf(map.pgm.body.c_str(), "P5 %d %d %d%n", &map.width,
                           &map.height, &map.maxval, &header) == 3;
  map.header_bytes = static_cast<std::size_t>(header) + 1;  // One blank.
  return map;
}

int MapServerMap::Pixel(double x_m, double y_m) const {
  const int col =
      static_cast<int>(std::floor((x_m - origin_x_m) / resolution_m));
  const int row =
      height - 1 -
      static_cast<int>(std::floor((y_m - origin_y_m) / resolution_m));
  const std::size_t i =
      header_bytes + static_cast<std::size_t>(row) * width + col;
  if (!parsed || col < 0 || col >= width || row < 0 || row >= height ||
      i >= pgm.body.size())
    return 205;
  return static_cast<uint8_t>(pgm.body[i]);
}

WsClient::WsClient(unsigned short port, const std::string& path,
                   const std::string& origin, const As& as,
                   const std::string& from)
    : ws_(ioc_) {
  std::optional<Credentials> c;
  if (path.rfind("/robot", 0) != 0) c = Resolve(port, as);
  ws_.set_option(websocket::stream_base::decorator(
      [origin, c](websocket::request_type& req) {
        if (!origin.empty()) req.set(http::field::origin, origin);
        if (c) req.set(http::field::cookie, c->cookie);
      }));
  beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
  tcp::socket& socket = beast::get_lowest_layer(ws_).socket();
  socket.open(tcp::v4());
  socket.bind({net::ip::make_address(from), 0});
  beast::get_lowest_layer(ws_).connect(
      tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  ws_.handshake("127.0.0.1:" + std::to_string(port), path);
  beast::get_lowest_layer(ws_).expires_never();
  ws_.read_message_max(64 << 20);
}

void WsClient::SendText(const std::string& text) {
  ws_.text(true);
  ws_.write(net::buffer(text));
}

bool WsClient::SendExpectingTooBig(const std::string& text) {
  ws_.text(true);
  beast::error_code ec;
  ws_.write(net::buffer(text), ec);
  if (ec) return false;
  while (Read(5)) {
  }
  return close_code() == 1009;
}

void WsClient::SendBinary(const std::string& bytes) {
  ws_.binary(true);
  ws_.write(net::buffer(bytes));
}

std::optional<std::string> WsClient::Read(double timeout_s) {
  // A read that timed out stays pending and is picked up by the next call:
  // cancelling a WebSocket read would leave the stream unusable.
  if (!read_pending_) {
    read_pending_ = true;
    read_done_ = false;
    read_result_.reset();
    buffer_.consume(buffer_.size());
    ws_.async_read(buffer_, [this](beast::error_code ec, std::size_t) {
      read_done_ = true;
      if (!ec) {
        read_result_ = beast::buffers_to_string(buffer_.data());
      } else {
        last_error_ = ec.message();
        // The peer's close frame may have arrived even when echoing it failed.
        if (ec == websocket::error::closed ||
            ws_.reason().code != websocket::close_code::none) {
          close_code_ = static_cast<int>(ws_.reason().code);
        }
      }
    });
  }
  ioc_.restart();
  ioc_.run_for(
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
  // The peer's close frame came in, and the read is still echoing it: Beast
  // reports the stream closed before the read completes. Let it finish, so
  // the close code is known when is_open() says false (a slow station made
  // a test see a closed stream without its code).
  if (!read_done_ && !ws_.is_open()) {
    ioc_.restart();
    ioc_.run_for(std::chrono::seconds(5));
  }
  if (!read_done_) return std::nullopt;
  read_pending_ = false;
  return std::move(read_result_);
}

nlohmann::json Health(const StationProcess& station) {
  const auto r = HttpGet(station.port(), "/api/health");
  if (r.status != 200) return nlohmann::json::object();
  auto j = nlohmann::json::parse(r.body, nullptr, false);
  return j.is_discarded() ? nlohmann::json::object() : j;
}

}  // namespace canary::testing
