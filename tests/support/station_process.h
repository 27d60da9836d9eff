// Test support: runs the real canary-station (and canary-sim) binaries as
// child processes on a free loopback port with a private temporary folder,
// plus small synchronous HTTP and WebSocket clients built on Beast.
#ifndef CANARY_TESTS_SUPPORT_STATION_PROCESS_H_
#define CANARY_TESTS_SUPPORT_STATION_PROCESS_H_

#include <sys/types.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace canary::testing {

// A logged-in operator: the session cookie and the CSRF token.
struct Credentials {
  std::string cookie;  // "canary_session=..."
  std::string csrf_token;
};
// The credentials HttpGet, HttpPost and WsClient use for the station on
// 'port' unless told otherwise (StationProcess registers its admin's).
void SetDefaultCredentials(unsigned short port,
                           std::optional<Credentials> credentials);
std::optional<Credentials> DefaultCredentials(unsigned short port);

std::string BinDir();  // $CANARY_BIN_DIR, else the build's bin/.
// A file under ../shared/datasets beside the source tree.
std::string DatasetPath(const std::string& relative);

// A child process; killed (SIGKILL) on destruction if still running.
class ChildProcess {
 public:
  // Output (stdout and stderr) goes to 'log_path'. With 'relay_log' it goes
  // through a pipe that this process copies to the file, so the child's own
  // file limits (RLIMIT_FSIZE, see storage_failure_test.cc) never cut its log.
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::string& log_path, bool relay_log = false);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  void Signal(int signal);
  // Waits up to 'timeout_s'; the exit status (WEXITSTATUS, or 128+signal), or
  // nullopt on timeout.
  std::optional<int> Wait(double timeout_s);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  std::thread relay_;  // Copies the child's output to the log file.
};

class StationProcess {
 public:
  // Starts canary-station on 127.0.0.1:0 with a fresh database; waits until
  // it listens.
  // Creates the admin account kAdminName and logs it in; HttpGet, HttpPost
  // and WsClient then use that session for this station.
  explicit StationProcess(const std::vector<std::string>& extra_args = {},
                          bool relay_log = false);
  static constexpr const char* kAdminName = "it-admin";
  static constexpr const char* kAdminPassword = "it-admin password";
  ~StationProcess();
  unsigned short port() const { return port_; }
  const std::filesystem::path& dir() const { return dir_; }
  std::string db_path() const { return (dir_ / "canary.db").string(); }
  std::string log() const;  // The station's log so far.
  ChildProcess& process() { return *process_; }
  // Provisions robot 'id' in this station's database (canary-station robots
  // add, or rotate if the database already has it) and writes the token to
  // token_dir()/ID.token. Returns the token; the same one on later calls.
  std::string Provision(const std::string& id, const std::string& kind = "ugv");
  std::filesystem::path token_dir() const { return dir_ / "tokens"; }
  // Creates an account with canary-station users add (throws on failure).
  void AddUser(const std::string& name, const std::string& role,
               const std::string& password);
  // Logs in through POST /api/login; nullopt if refused.
  std::optional<Credentials> Login(const std::string& name,
                                   const std::string& password);
  // Stops the station (SIGTERM) and starts it again on the same database
  // and port,
  // through 'wrapper' when given (a program and its arguments that run the
  // station's command line, e.g. {"/usr/bin/prlimit", "--fsize=0:unlimited"};
  // the log is then relayed through a pipe); logs the admin in again.
  void Restart(const std::vector<std::string>& wrapper = {});
  // Runs canary-sim against this station to completion; its exit status.
  // The robots named by --robots (default ugv1) are provisioned first and
  // --token-dir is added.
  int RunSim(const std::vector<std::string>& args, double timeout_s);
  // Starts canary-sim against this station and returns at once.
  std::unique_ptr<ChildProcess> StartSim(const std::vector<std::string>& args);

 private:
  // Starts the station and waits until it listens and the admin is in.
  void Start(const std::vector<std::string>& wrapper, bool relay_log,
             bool create_admin);
  std::map<std::string, std::string> tokens_;
  std::vector<std::string> args_;  // The station's command line.
  std::filesystem::path dir_;
  std::unique_ptr<ChildProcess> process_;
  unsigned short port_ = 0;
};

struct HttpResult {
  int status = 0;
  std::string content_type;
  std::string body;
  std::map<std::string, std::string> headers;  // Lower-case names.
};
// Who a request is sent as: the port's default credentials, nobody, or
// given ones.
struct As {
  static As Default() { return {}; }
  static As Nobody() {
    As a;
    a.anonymous = true;
    return a;
  }
  static As User(Credentials c) {
    As a;
    a.credentials = std::move(c);
    return a;
  }
  bool anonymous = false;
  std::optional<Credentials> credentials;
  bool send_csrf = true;
};
HttpResult HttpGet(unsigned short port, const std::string& target,
                   const As& as = As::Default());
// GET /api/health as JSON; an empty object when it does not answer 200.
nlohmann::json Health(const StationProcess& station);
// The site map from GET /api/maps/occupancy.pgm and .yaml, read as ROS
// map_server reads it.
struct MapServerMap {
  HttpResult pgm, yaml;
  bool parsed = false;  // Both answered 200 and their headers parsed.
  double resolution_m = 0, origin_x_m = 0, origin_y_m = 0;
  int width = 0, height = 0, maxval = 0;
  std::size_t header_bytes = 0;  // Of the PGM, before its pixels.
  // The pixel at site (x, y): 0 occupied, 254 free, 205 unknown (also
  // outside the image).
  int Pixel(double x_m, double y_m) const;
};
MapServerMap GetMapServerMap(unsigned short port);
// POSTs 'body' as application/json with the CSRF token; 'origin' is sent
// when not empty.
HttpResult HttpPost(unsigned short port, const std::string& target,
                    const std::string& body, const std::string& origin = "",
                    const As& as = As::Default());
// Any method; 'headers' are added as given.
HttpResult HttpCall(unsigned short port, const std::string& method,
                    const std::string& target, const std::string& body,
                    const As& as,
                    const std::map<std::string, std::string>& headers = {});

// A blocking WebSocket client with a read timeout.
class WsClient {
 public:
  // Throws if the handshake is refused. 'origin' is sent as the Origin
  // header when not empty (as a browser would).
  // Dashboard paths (not /robot) send the port's default session cookie
  // unless 'as' says otherwise.
  // 'from' is the client's address (any of 127.0.0.0/8).
  WsClient(unsigned short port, const std::string& path,
           const std::string& origin = "", const As& as = As::Default(),
           const std::string& from = "127.0.0.1");
  void SendText(const std::string& text);
  // Sends a frame the station is expected to refuse as too big (1009): true
  // when the station's close frame was read, false when the station hung up
  // before the frame was out (the write broke; a race the test cannot
  // avoid), so the caller looks for the refusal in the station's log.
  bool SendExpectingTooBig(const std::string& text);
  void SendBinary(const std::string& bytes);
  // The next text frame, or nullopt on timeout or close.
  std::optional<std::string> Read(double timeout_s);
  // After Read() returned nullopt: the close code the peer sent, if any.
  std::optional<int> close_code() const { return close_code_; }
  bool is_open() const { return ws_.is_open(); }
  const std::string& last_error() const { return last_error_; }

 private:
  boost::asio::io_context ioc_;
  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::beast::flat_buffer buffer_;
  bool read_pending_ = false;  // A read outlived its Read() call.
  bool read_done_ = false;
  std::optional<std::string> read_result_;
  std::optional<int> close_code_;
  std::string last_error_;
};

}  // namespace canary::testing

#endif  // CANARY_TESTS_SUPPORT_STATION_PROCESS_H_
