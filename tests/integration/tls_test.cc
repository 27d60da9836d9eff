// TLS end to end against the real station binary: a self-signed certificate
// created on first start (key 0600, names localhost and 127.0.0.1) and kept
// on restart; HTTPS for the dashboard and the API with Secure cookies; no
// plain HTTP on the TLS port; WSS for dashboards and robots, where a robot
// pinned to the station's certificate links and one without it (or pinned
// to another) does not, and says why. And plain HTTP is refused on a
// non-loopback address.
//
// StationProcess logs its admin in over plain HTTP, so these tests run the
// station themselves.
#include "server/net/tls.h"

#include <gtest/gtest.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/station_process.h"

namespace canary {
namespace {

namespace fs = std::filesystem;
namespace net = boost::asio;
namespace ssl = net::ssl;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Json = nlohmann::json;
using testing::BinDir;
using testing::ChildProcess;

constexpr const char* kAdmin = "tls-admin";
constexpr const char* kPassword = "tls admin password";

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Polls 'done' every 50 ms for up to 'timeout_s'.
bool WaitFor(const std::function<bool()>& done, double timeout_s) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

// The value after "TLS certificate SHA-256 fingerprint " in a station log.
std::string LoggedFingerprint(const std::string& log) {
  const std::string key = "TLS certificate SHA-256 fingerprint ";
  const auto at = log.find(key);
  if (at == std::string::npos) return "";
  const auto start = at + key.size();
  return log.substr(start, log.find_first_of(" \n", start) - start);
}

struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
std::unique_ptr<X509, X509Free> LoadCertificate(const fs::path& path) {
  FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return nullptr;
  std::unique_ptr<X509, X509Free> cert(
      PEM_read_X509(f, nullptr, nullptr, nullptr));
  std::fclose(f);
  return cert;
}

// "AB:CD:..." of the certificate's DER, as an operator's tool shows it.
std::string Sha256Fingerprint(X509* cert) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  X509_digest(cert, EVP_sha256(), md, &n);
  std::string out;
  char hex[4];
  for (unsigned int i = 0; i < n; ++i) {
    std::snprintf(hex, sizeof hex, i ? ":%02X" : "%02X", md[i]);
    out += hex;
  }
  return out;
}

// The certificate's subject alternative names: "DNS:x", "IP:a.b.c.d".
std::set<std::string> SubjectAltNames(X509* cert) {
  std::set<std::string> out;
  auto* names = static_cast<GENERAL_NAMES*>(
      X509_get_ext_d2i(cert, NID_subject_alt_name, nullptr, nullptr));
  if (names == nullptr) return out;
  for (int i = 0; i < sk_GENERAL_NAME_num(names); ++i) {
    const GENERAL_NAME* n = sk_GENERAL_NAME_value(names, i);
    if (n->type == GEN_DNS) {
      out.insert("DNS:" + std::string(reinterpret_cast<const char*>(
                                          ASN1_STRING_get0_data(n->d.dNSName)),
                                      ASN1_STRING_length(n->d.dNSName)));
    } else if (n->type == GEN_IPADD &&
               ASN1_STRING_length(n->d.iPAddress) == 4) {
      const unsigned char* b = ASN1_STRING_get0_data(n->d.iPAddress);
      out.insert("IP:" + std::to_string(b[0]) + "." + std::to_string(b[1]) +
                 "." + std::to_string(b[2]) + "." + std::to_string(b[3]));
    }
  }
  GENERAL_NAMES_free(names);
  return out;
}

// A client context that trusts only 'ca_file' and verifies the peer.
std::unique_ptr<ssl::context> ClientContext(const std::string& ca_file) {
  auto ctx = std::make_unique<ssl::context>(ssl::context::tls_client);
  ctx->set_verify_mode(ssl::verify_peer);
  ctx->load_verify_file(ca_file);
  return ctx;
}

// Makes 'stream' check the certificate against 'host' (IP or DNS name).
template <class SslStream>
void ExpectHost(SslStream& stream, const std::string& host) {
  SSL* s = stream.native_handle();
  boost::system::error_code ec;
  net::ip::make_address(host, ec);
  if (!ec) {
    ASSERT_EQ(X509_VERIFY_PARAM_set1_ip_asc(SSL_get0_param(s), host.c_str()),
              1);
  } else {
    ASSERT_EQ(SSL_set1_host(s, host.c_str()), 1);
    ASSERT_EQ(SSL_set_tlsext_host_name(s, host.c_str()), 1);
  }
}

// A TLS handshake with 127.0.0.1:port trusting 'ca_file' and expecting
// 'host'; "" on success, else why it failed (with the verify reason).
std::string TryHandshake(unsigned short port, const std::string& ca_file,
                         const std::string& host) {
  net::io_context ioc;
  auto ctx = ClientContext(ca_file);
  beast::ssl_stream<beast::tcp_stream> stream(ioc, *ctx);
  ExpectHost(stream, host);
  beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(10));
  beast::get_lowest_layer(stream).connect(
      tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::error_code ec;
  stream.handshake(ssl::stream_base::client, ec);
  if (!ec) {
    stream.shutdown(ec);
    return "";
  }
  const long v = SSL_get_verify_result(stream.native_handle());
  return ec.message() +
         (v != X509_V_OK ? std::string(": ") + X509_verify_cert_error_string(v)
                         : std::string());
}

struct HttpsResult {
  int status = 0;
  std::string body;
  std::vector<std::string> set_cookies;
  http::response<http::string_body> response;
};

// One HTTPS request to 127.0.0.1:port, verifying against 'ca_file' for
// host 127.0.0.1. Throws on any failure.
HttpsResult HttpsCall(unsigned short port, const std::string& ca_file,
                      http::verb method, const std::string& target,
                      const std::string& body = "",
                      const std::string& cookie = "",
                      const std::string& csrf = "") {
  net::io_context ioc;
  auto ctx = ClientContext(ca_file);
  beast::ssl_stream<beast::tcp_stream> stream(ioc, *ctx);
  ExpectHost(stream, "127.0.0.1");
  beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(10));
  beast::get_lowest_layer(stream).connect(
      tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  stream.handshake(ssl::stream_base::client);
  http::request<http::string_body> req{method, target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  if (!cookie.empty()) req.set(http::field::cookie, cookie);
  if (!csrf.empty()) req.set("X-CSRF-Token", csrf);
  if (!body.empty()) req.set(http::field::content_type, "application/json");
  req.body() = body;
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  HttpsResult out;
  http::read(stream, buffer, out.response);
  out.status = static_cast<int>(out.response.result_int());
  out.body = out.response.body();
  for (const auto& field : out.response)
    if (field.name() == http::field::set_cookie)
      out.set_cookies.emplace_back(field.value());
  beast::error_code ec;
  stream.shutdown(ec);
  return out;
}

// A dashboard over WSS: TLS verified against 'ca_file', then the upgrade
// with the session cookie and the station's own https origin.
class WssClient {
 public:
  WssClient(unsigned short port, const std::string& ca_file,
            const std::string& path, const std::string& cookie)
      : ctx_(ClientContext(ca_file)), ws_(ioc_, *ctx_) {
    const std::string host = "127.0.0.1:" + std::to_string(port);
    ExpectHost(ws_.next_layer(), "127.0.0.1");
    ws_.set_option(websocket::stream_base::decorator(
        [cookie, host](websocket::request_type& req) {
          req.set(http::field::origin, "https://" + host);
          if (!cookie.empty()) req.set(http::field::cookie, cookie);
        }));
    auto& tcp_layer = beast::get_lowest_layer(ws_);
    tcp_layer.expires_after(std::chrono::seconds(10));
    tcp_layer.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws_.next_layer().handshake(ssl::stream_base::client);
    ws_.handshake(host, path);
    tcp_layer.expires_never();
    ws_.read_message_max(64 << 20);
  }
  // The next text frame, or nullopt on timeout or error.
  std::optional<std::string> Read(double timeout_s) {
    if (!pending_) {
      pending_ = true;
      done_ = false;
      buffer_.consume(buffer_.size());
      ws_.async_read(buffer_, [this](beast::error_code ec, std::size_t) {
        done_ = true;
        result_.reset();
        if (!ec) result_ = beast::buffers_to_string(buffer_.data());
      });
    }
    ioc_.restart();
    ioc_.run_for(
        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
    if (!done_) return std::nullopt;
    pending_ = false;
    return result_;
  }

 private:
  net::io_context ioc_;
  std::unique_ptr<ssl::context> ctx_;
  websocket::stream<beast::ssl_stream<beast::tcp_stream>> ws_;
  beast::flat_buffer buffer_;
  bool pending_ = false;
  bool done_ = false;
  std::optional<std::string> result_;
};

// canary-station with --tls-self-signed on 127.0.0.1:0 in a private folder.
class TlsStation {
 public:
  TlsStation() {
    std::random_device rd;
    dir_ =
        fs::temp_directory_path() /
        ("canary-tls-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
    fs::create_directories(dir_ / "tokens");
  }
  ~TlsStation() {
    process_.reset();
    std::error_code ec;
    if (std::getenv("CANARY_KEEP_TEST_DIRS") == nullptr)
      fs::remove_all(dir_, ec);
  }
  const fs::path& dir() const { return dir_; }
  std::string cert() const { return (dir_ / "tls" / "cert.pem").string(); }
  std::string key() const { return (dir_ / "tls" / "key.pem").string(); }
  std::string db() const { return (dir_ / "canary.db").string(); }
  std::string token_dir() const { return (dir_ / "tokens").string(); }
  unsigned short port() const { return port_; }
  std::string log() const { return ReadFile(dir_ / log_name_); }
  std::string log(const std::string& name) const {
    return ReadFile(dir_ / name);
  }

  // Starts the station (logging to 'log_name') and waits until it listens.
  void Start(const std::string& log_name = "station.log") {
    log_name_ = log_name;
    const fs::path port_file = dir_ / "port";
    fs::remove(port_file);
    process_ = std::make_unique<ChildProcess>(
        BinDir() + "/canary-station",
        std::vector<std::string>{"--listen", "127.0.0.1:0", "--port-file",
                                 port_file.string(), "--db", db(), "--tls-cert",
                                 cert(), "--tls-key", key(),
                                 "--tls-self-signed"},
        (dir_ / log_name).string());
    port_ = 0;
    const bool up = WaitFor(
        [&] {
          std::ifstream in(port_file);
          int p = 0;
          if (in >> p && p > 0) port_ = static_cast<unsigned short>(p);
          return port_ != 0;
        },
        15);
    if (!up) throw std::runtime_error("the station did not start:\n" + log());
  }
  // SIGTERM and the exit status.
  std::optional<int> Stop() {
    process_->Signal(SIGTERM);
    auto status = process_->Wait(15);
    process_.reset();
    return status;
  }

  // An admin account (canary-station users add) and its session cookie
  // and CSRF token from POST /api/login over HTTPS.
  std::pair<std::string, std::string> LogInAdmin() {
    const std::string cmd = BinDir() + "/canary-station users add " + kAdmin +
                            " --role admin --db " + db() + " 2>>" +
                            (dir_ / "provision.log").string();
    FILE* pipe = ::popen(cmd.c_str(), "w");
    if (pipe == nullptr) throw std::runtime_error("popen failed");
    std::fputs((std::string(kPassword) + "\n").c_str(), pipe);
    if (::pclose(pipe) != 0) throw std::runtime_error("users add failed");
    const auto r =
        HttpsCall(port_, cert(), http::verb::post, "/api/login",
                  Json{{"name", kAdmin}, {"password", kPassword}}.dump());
    if (r.status != 200 || r.set_cookies.empty())
      throw std::runtime_error("login failed: " + r.body);
    last_login_ = r;
    const std::string cookie =
        r.set_cookies.front().substr(0, r.set_cookies.front().find(';'));
    return {cookie, Json::parse(r.body).value("csrf_token", "")};
  }
  const HttpsResult& last_login() const { return last_login_; }

  // canary-station robots add ID: the token, also in token_dir()/ID.token.
  std::string Provision(const std::string& id) {
    const std::string cmd = BinDir() + "/canary-station robots add " + id +
                            " --kind ugv --db " + db() + " 2>>" +
                            (dir_ / "provision.log").string();
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (pipe == nullptr) throw std::runtime_error("popen failed");
    std::string out;
    char buf[256];
    while (std::fgets(buf, sizeof buf, pipe) != nullptr) out += buf;
    if (::pclose(pipe) != 0 || out.empty())
      throw std::runtime_error("robots add " + id + " failed");
    while (!out.empty() && std::isspace(static_cast<unsigned char>(out.back())))
      out.pop_back();
    std::ofstream(dir_ / "tokens" / (id + ".token")) << out << "\n";
    return out;
  }

  // Starts canary-sim for robot 'id' on wss://127.0.0.1:PORT/robot.
  std::unique_ptr<ChildProcess> StartSim(const std::string& id,
                                         const std::vector<std::string>& extra,
                                         const std::string& log_name) {
    std::vector<std::string> args = {
        "--station",   "wss://127.0.0.1:" + std::to_string(port_) + "/robot",
        "--robots",    id,
        "--token-dir", token_dir()};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<ChildProcess>(BinDir() + "/canary-sim", args,
                                          (dir_ / log_name).string());
  }

 private:
  fs::path dir_;
  std::string log_name_ = "station.log";
  std::unique_ptr<ChildProcess> process_;
  unsigned short port_ = 0;
  HttpsResult last_login_;
};

// Robot 'id' in GET /api/robots (over HTTPS), or null; 'raw' gets the
// answer for failure messages.
Json RobotState(TlsStation& station, const std::string& cookie,
                const std::string& id, std::string* raw = nullptr) {
  const auto r = HttpsCall(station.port(), station.cert(), http::verb::get,
                           "/api/robots", "", cookie);
  if (raw != nullptr) *raw = std::to_string(r.status) + " " + r.body;
  if (r.status != 200) return nullptr;
  const Json all = Json::parse(r.body);
  for (const auto& robot : all["robots"])
    if (robot.value("id", "") == id) return robot;
  return nullptr;
}

TEST(TlsTest, SelfSignedCertificateIsCreatedSafelyAndVerifies) {
  TlsStation station;
  station.Start();
  EXPECT_NE(station.log().find("created a self-signed certificate"),
            std::string::npos)
      << station.log();

  // The key is the operator's alone.
  struct stat st {};
  ASSERT_EQ(::stat(station.key().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);

  auto cert = LoadCertificate(station.cert());
  ASSERT_TRUE(cert);
  const auto names = SubjectAltNames(cert.get());
  EXPECT_TRUE(names.count("DNS:localhost")) << ::testing::PrintToString(names);
  EXPECT_TRUE(names.count("IP:127.0.0.1")) << ::testing::PrintToString(names);
  EXPECT_EQ(X509_check_host(cert.get(), "localhost", 0, 0, nullptr), 1);
  EXPECT_EQ(X509_check_ip_asc(cert.get(), "127.0.0.1", 0), 1);
  // The fingerprint the log shows is this certificate's.
  EXPECT_EQ(LoggedFingerprint(station.log()), Sha256Fingerprint(cert.get()));

  // A client that trusts the certificate file verifies it for either name.
  EXPECT_EQ(TryHandshake(station.port(), station.cert(), "127.0.0.1"), "");
  EXPECT_EQ(TryHandshake(station.port(), station.cert(), "localhost"), "");
  // ... but not for a name it does not carry.
  EXPECT_NE(TryHandshake(station.port(), station.cert(), "canary.invalid"), "");
  // A client that trusts another certificate (same names, another key)
  // refuses it.
  const std::string other_cert =
      (station.dir() / "other" / "cert.pem").string();
  ASSERT_TRUE(server::CreateSelfSignedCertificate(
      other_cert, (station.dir() / "other" / "key.pem").string(),
      {"localhost", "127.0.0.1"}));
  const std::string refused =
      TryHandshake(station.port(), other_cert, "127.0.0.1");
  EXPECT_NE(refused, "");
  EXPECT_NE(refused.find("certificate verify failed"), std::string::npos)
      << refused;
}

TEST(TlsTest, HttpsServesPagesAndSecureCookies) {
  TlsStation station;
  station.Start();
  const auto page =
      HttpsCall(station.port(), station.cert(), http::verb::get, "/login.html");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.body.find("<"), std::string::npos);

  const auto [cookie, csrf] = station.LogInAdmin();
  const auto& login = station.last_login();
  ASSERT_EQ(login.set_cookies.size(), 1u);
  const std::string& set_cookie = login.set_cookies.front();
  EXPECT_EQ(set_cookie.rfind("canary_session=", 0), 0u) << set_cookie;
  EXPECT_NE(set_cookie.find("; Secure"), std::string::npos) << set_cookie;
  EXPECT_NE(set_cookie.find("HttpOnly"), std::string::npos) << set_cookie;
  EXPECT_NE(set_cookie.find("SameSite=Strict"), std::string::npos)
      << set_cookie;
  EXPECT_FALSE(csrf.empty());

  // The session works over HTTPS.
  const auto session = HttpsCall(station.port(), station.cert(),
                                 http::verb::get, "/api/session", "", cookie);
  EXPECT_EQ(session.status, 200) << session.body;
  EXPECT_NE(session.body.find(kAdmin), std::string::npos) << session.body;
}

// Whether a TLS 1.2 client offering only 'ciphers' completes a handshake
// with the station on 'port'.
bool Tls12HandshakeWith(unsigned short port, const std::string& ca_file,
                        const char* ciphers) {
  net::io_context ioc;
  auto ctx = ClientContext(ca_file);
  SSL_CTX_set_max_proto_version(ctx->native_handle(), TLS1_2_VERSION);
  if (SSL_CTX_set_cipher_list(ctx->native_handle(), ciphers) != 1)
    throw std::runtime_error(std::string("this OpenSSL lacks ") + ciphers);
  beast::ssl_stream<beast::tcp_stream> stream(ioc, *ctx);
  beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(10));
  beast::get_lowest_layer(stream).connect(
      tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::error_code ec;
  stream.handshake(ssl::stream_base::client, ec);
  return !ec;
}

// Mozilla's intermediate profile: CBC suites no longer connect; HSTS under
// TLS. (RSA key exchange, `openssl s_client -tls1_2 -cipher AES128-SHA`,
// needs an RSA certificate: the cipher list test in server/net covers it.)
TEST(TlsTest, WeakTls12CiphersAreRefusedAndHstsIsSent) {
  TlsStation station;
  station.Start();
  for (const char* weak : {"ECDHE-ECDSA-AES128-SHA", "ECDHE-ECDSA-AES256-SHA",
                           "ECDHE-ECDSA-AES128-SHA256"}) {
    EXPECT_FALSE(Tls12HandshakeWith(station.port(), station.cert(), weak))
        << weak;
  }
  EXPECT_TRUE(Tls12HandshakeWith(station.port(), station.cert(),
                                 "ECDHE-ECDSA-AES128-GCM-SHA256"));
  EXPECT_TRUE(Tls12HandshakeWith(station.port(), station.cert(),
                                 "ECDHE-ECDSA-CHACHA20-POLY1305"));
  const auto page =
      HttpsCall(station.port(), station.cert(), http::verb::get, "/login.html");
  EXPECT_EQ(page.response["Strict-Transport-Security"], "max-age=63072000");
  const auto missing =
      HttpsCall(station.port(), station.cert(), http::verb::get, "/nope");
  EXPECT_EQ(missing.response["Strict-Transport-Security"], "max-age=63072000");
}

TEST(TlsTest, PlainHttpToTheTlsPortGetsNoHttpResponse) {
  TlsStation station;
  station.Start();
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(
      tcp::endpoint(net::ip::make_address("127.0.0.1"), station.port()));
  const std::string request = "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:" +
                              std::to_string(station.port()) + "\r\n\r\n";
  net::write(socket, net::buffer(request));
  std::string received;
  char buf[4096];
  bool closed = false;
  std::function<void()> read_more = [&] {
    socket.async_read_some(net::buffer(buf),
                           [&](boost::system::error_code ec, std::size_t n) {
                             received.append(buf, n);
                             if (ec) {
                               closed = true;
                               return;
                             }
                             read_more();
                           });
  };
  read_more();
  ioc.run_for(std::chrono::seconds(12));  // The handshake timeout is 10 s.
  EXPECT_EQ(received.find("HTTP/"), std::string::npos) << received;
  EXPECT_TRUE(closed) << "the station kept a plain connection open";
  // Counted for the operator, and the station still serves TLS.
  const std::string cookie = station.LogInAdmin().first;
  const auto health = HttpsCall(station.port(), station.cert(), http::verb::get,
                                "/api/health", "", cookie);
  ASSERT_EQ(health.status, 200) << health.body;
  EXPECT_EQ(Json::parse(health.body).value("tls_handshakes_failed", -1), 1)
      << health.body;
}

TEST(TlsTest, DashboardLiveFeedOverWss) {
  TlsStation station;
  station.Start();
  const auto [cookie, csrf] = station.LogInAdmin();
  WssClient live(station.port(), station.cert(), "/live", cookie);
  bool got_snapshot = false;
  for (int i = 0; i < 5 && !got_snapshot; ++i) {
    const auto frame = live.Read(5);
    ASSERT_TRUE(frame) << "no frame on /live";
    got_snapshot = Json::parse(*frame).value("type", "") == "snapshot";
  }
  EXPECT_TRUE(got_snapshot);
  // Without the session the upgrade is refused, TLS or not.
  EXPECT_THROW(WssClient(station.port(), station.cert(), "/live", ""),
               std::exception);
}

TEST(TlsTest, PinnedRobotLinksAndUnpinnedOnesDoNot) {
  TlsStation station;
  station.Start();
  // Not a structured binding: clang 14 (the sanitizer tree) cannot capture
  // one in a lambda.
  const std::string cookie = station.LogInAdmin().first;
  station.Provision("ugv1");
  station.Provision("ugv2");
  station.Provision("ugv3");
  const std::string other_cert =
      (station.dir() / "other" / "cert.pem").string();
  ASSERT_TRUE(server::CreateSelfSignedCertificate(
      other_cert, (station.dir() / "other" / "key.pem").string(),
      {"localhost", "127.0.0.1"}));

  // No --ca-file (the system's CAs) and another station's certificate: both
  // keep trying in the background while the pinned one runs.
  auto unpinned = station.StartSim("ugv2", {"--speed", "4"}, "sim-ugv2.log");
  auto wrong = station.StartSim(
      "ugv3", {"--speed", "4", "--ca-file", other_cert}, "sim-ugv3.log");
  auto pinned = station.StartSim(
      "ugv1", {"--ca-file", station.cert(), "--duration", "12", "--speed", "3"},
      "sim-ugv1.log");
  std::string robots;
  EXPECT_TRUE(WaitFor(
      [&] {
        const Json r = RobotState(station, cookie, "ugv1", &robots);
        return r.is_object() && r.value("connected", false);
      },
      20))
      << robots << "\n"
      << station.log("sim-ugv1.log");
  // Everything it sent was acknowledged (canary-sim exits 0 only then).
  EXPECT_EQ(pinned->Wait(60), 0) << station.log("sim-ugv1.log");
  EXPECT_NE(station.log("sim-ugv1.log")
                .find("connected to wss://127.0.0.1:" +
                      std::to_string(station.port()) + "/robot"),
            std::string::npos)
      << station.log("sim-ugv1.log");
  const Json ugv1 = RobotState(station, cookie, "ugv1");
  ASSERT_TRUE(ugv1.is_object());
  EXPECT_FALSE(ugv1["gas"].empty()) << ugv1.dump();

  for (const auto& [id, log_name] :
       {std::pair<std::string, std::string>{"ugv2", "sim-ugv2.log"},
        {"ugv3", "sim-ugv3.log"}}) {
    SCOPED_TRACE(id);
    EXPECT_TRUE(WaitFor(
        [&, log_name = log_name] {
          return station.log(log_name).find("did not verify") !=
                 std::string::npos;
        },
        20))
        << station.log(log_name);
    const std::string log = station.log(log_name);
    EXPECT_NE(log.find("certificate verify failed"), std::string::npos) << log;
    EXPECT_NE(log.find("self-signed certificate"), std::string::npos) << log;
    EXPECT_EQ(log.find("connected to"), std::string::npos) << log;
    // The station never had it (it lists robots once they linked).
    std::string robots_seen;
    const Json r = RobotState(station, cookie, id, &robots_seen);
    EXPECT_TRUE(r.is_null()) << robots_seen;
  }
  EXPECT_NE(station.log("sim-ugv2.log").find("the system's CAs"),
            std::string::npos);
  EXPECT_NE(station.log("sim-ugv3.log").find(other_cert), std::string::npos);
  for (auto* sim : {unpinned.get(), wrong.get()}) {
    sim->Signal(SIGTERM);
    EXPECT_EQ(sim->Wait(20), 1);  // Nothing delivered.
  }
  EXPECT_NE(station.log("sim-ugv2.log").find("did not verify"),
            std::string::npos);
}

TEST(TlsTest, RestartedStationKeepsItsCertificate) {
  TlsStation station;
  station.Start("station-1.log");
  const std::string first = LoggedFingerprint(station.log("station-1.log"));
  ASSERT_FALSE(first.empty()) << station.log("station-1.log");
  const std::string cert_pem = ReadFile(station.cert());
  const std::string key_pem = ReadFile(station.key());
  EXPECT_EQ(station.Stop(), 0);

  station.Start("station-2.log");
  const std::string second_log = station.log("station-2.log");
  EXPECT_EQ(LoggedFingerprint(second_log), first) << second_log;
  EXPECT_EQ(second_log.find("created a self-signed certificate"),
            std::string::npos)
      << second_log;
  EXPECT_EQ(ReadFile(station.cert()), cert_pem);
  EXPECT_EQ(ReadFile(station.key()), key_pem);
  // Robots and browsers that pinned it still trust it.
  EXPECT_EQ(TryHandshake(station.port(), station.cert(), "127.0.0.1"), "");
}

TEST(TlsTest, PlainHttpOnANonLoopbackAddressIsRefused) {
  TlsStation station;  // Only for its folder.
  const fs::path port_file = station.dir() / "port";
  // Refused before it binds: nothing listens on 0.0.0.0.
  ChildProcess plain(BinDir() + "/canary-station",
                     {"--listen", "0.0.0.0:0", "--port-file",
                      port_file.string(), "--db", station.db()},
                     (station.dir() / "plain.log").string());
  EXPECT_EQ(plain.Wait(15), 2);
  const std::string log = station.log("plain.log");
  EXPECT_NE(log.find("--allow-plain-remote"), std::string::npos) << log;
  EXPECT_NE(log.find("refusing plain HTTP"), std::string::npos) << log;
  EXPECT_EQ(log.find("listening on"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(port_file));
}

}  // namespace
}  // namespace canary
