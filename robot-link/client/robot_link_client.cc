#include "robot-link/client/robot_link_client.h"

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>

#include <algorithm>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <future>
#include <mutex>
#include <random>
#include <sstream>
#include <variant>

#include "common/logging.h"
#include "robot-link/client/outbox_store.h"
#include "robot-link/protocol/codec.h"
#include "robot-link/transport/byte_stream.h"

namespace canary::robot_link {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace ssl = net::ssl;
using tcp = net::ip::tcp;

namespace {

// "HOST:PORT" as the Host header wants it (an IPv6 address in brackets).
std::string HostAndPort(const WsUrl& url) {
  const bool v6 = url.host.find(':') != std::string::npos;
  return (v6 ? "[" + url.host + "]" : url.host) + ":" + url.port;
}

bool IsIpAddress(const std::string& host) {
  beast::error_code ec;
  net::ip::make_address(host, ec);
  return !ec;
}

// OpenSSL's reason for the most recent failure, or "".
std::string OpenSslReason() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof(buf));
  return buf;
}

}  // namespace

Result<WsUrl> ParseWsUrl(std::string_view url) {
  WsUrl out{"", "80", "/robot", false};
  // Schemes are case-insensitive (RFC 3986 § 3.1).
  std::string scheme(url.substr(0, std::min<std::size_t>(url.size(), 6)));
  for (auto& c : scheme)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::string_view rest;
  if (scheme.rfind("ws://", 0) == 0) {
    rest = url.substr(5);
  } else if (scheme == "wss://") {
    rest = url.substr(6);
    out.port = "443";
    out.tls = true;
  } else {
    return MakeError("bad_url",
                     "station URL must start with ws:// or wss:// (TLS)");
  }
  const auto slash = rest.find('/');
  std::string_view authority = rest.substr(0, slash);
  if (slash != std::string_view::npos && slash + 1 < rest.size()) {
    out.path = std::string(rest.substr(slash));
  }
  if (authority.find_first_of("@?#") != std::string_view::npos) {
    return MakeError("bad_url",
                     "station URL: only HOST[:PORT] before the path");
  }
  std::string_view host = authority, port;
  bool has_port = false;
  if (!authority.empty() && authority.front() == '[') {
    const auto close = authority.find(']');
    if (close == std::string_view::npos)
      return MakeError("bad_url", "station URL: '[' without ']'");
    host = authority.substr(1, close - 1);
    const std::string_view after = authority.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':')
        return MakeError("bad_url", "station URL: junk after ']'");
      port = after.substr(1);
      has_port = true;
    }
    beast::error_code ec;
    net::ip::make_address_v6(std::string(host), ec);
    if (ec) return MakeError("bad_url", "station URL: bad IPv6 address");
  } else if (const auto colon = authority.rfind(':');
             colon != std::string_view::npos) {
    if (authority.find(':') != colon) {
      return MakeError("bad_url",
                       "station URL: an IPv6 address goes in brackets");
    }
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
    has_port = true;
  }
  if (has_port) {
    if (port.empty() || port.size() > 5 ||
        port.find_first_not_of("0123456789") != std::string_view::npos ||
        std::stoi(std::string(port)) == 0 ||
        std::stoi(std::string(port)) > 65535) {
      return MakeError("bad_url", "bad port in station URL");
    }
    out.port = std::string(port);
  }
  if (host.empty()) return MakeError("bad_url", "no host in station URL");
  out.host = std::string(host);
  return out;
}

std::string FormatWsUrl(const WsUrl& url) {
  return (url.tls ? "wss://" : "ws://") + HostAndPort(url) + url.path;
}

class RobotLinkClient::Impl : public std::enable_shared_from_this<Impl> {
 public:
  explicit Impl(RobotLinkClientOptions options)
      : options_(std::move(options)),
        resolver_(ioc_),
        timer_(ioc_),
        heartbeat_timer_(ioc_),
        guard_(ioc_.get_executor()) {
    if (!options_.clock) {
      options_.clock = [] {
        return std::chrono::time_point_cast<std::chrono::nanoseconds>(
            std::chrono::system_clock::now());
      };
    }
  }

  net::io_context& ioc() { return ioc_; }

  Status Open() {
    if (auto st = OpenTls(); !st) return st;
    if (options_.state_dir.empty()) {
      boot_id_ = NewBootId();
      return OkStatus();
    }
    auto store = OutboxStore::Open(options_.state_dir, options_.robot_id,
                                   options_.fsync_outbox);
    if (!store) return Unexpected{store.error()};
    store_.emplace(std::move(store.value()));
    boot_id_ = store_->boot_id();
    next_seq_ = store_->first_free_seq();
    reserved_seq_ = next_seq_ - 1;
    run_first_seq_ = next_seq_;
    for (auto& e : store_->TakeLoaded()) {
      outbox_bytes_ += e.frame.size();
      outbox_.push_back(std::move(e));
    }
    outbox_loaded_ = outbox_.size();
    if (outbox_loaded_ > 0 || store_->skipped_on_load() > 0) {
      CANARY_LOG(Info) << "robot " << options_.robot_id << ": "
                       << outbox_loaded_
                       << " unacknowledged messages from the last run in "
                       << options_.state_dir << " ("
                       << store_->skipped_on_load() << " unreadable)";
    }
    UpdatePending();
    return OkStatus();
  }

  // The TLS client context for a wss:// station: TLS 1.2 or later, and the
  // station's certificate verified against the CA file or the system's CAs
  // (never without verification).
  Status OpenTls() {
    if (!options_.station.tls) {
      if (options_.ca_file.empty()) return OkStatus();
      return MakeError("bad_config", "a CA file (" + options_.ca_file +
                                         ") is given but the station " +
                                         FormatWsUrl(options_.station) +
                                         " is not wss://");
    }
    auto ctx = std::make_unique<ssl::context>(ssl::context::tls_client);
    if (SSL_CTX_set_min_proto_version(ctx->native_handle(), TLS1_2_VERSION) !=
        1) {
      return MakeError("tls", "cannot require TLS 1.2: " + OpenSslReason());
    }
    beast::error_code ec;
    ctx->set_verify_mode(ssl::verify_peer, ec);
    if (ec) return MakeError("tls", "cannot verify peers: " + ec.message());
    if (!options_.ca_file.empty()) {
      std::error_code fs_ec;
      if (!std::filesystem::is_regular_file(options_.ca_file, fs_ec)) {
        return MakeError("tls", "cannot read the CA file " + options_.ca_file);
      }
      ctx->load_verify_file(options_.ca_file, ec);
      if (ec) {
        return MakeError("tls", "cannot load the CA file " + options_.ca_file +
                                    ": " + ec.message());
      }
    } else {
      ctx->set_default_verify_paths(ec);
      if (ec) {
        return MakeError(
            "tls", "cannot load the system's CA certificates: " + ec.message());
      }
    }
    tls_ = std::move(ctx);
    return OkStatus();
  }

  void Begin() {
    running_ = true;
    net::post(ioc_, [self = shared_from_this()] {
      self->DoResolve();
      self->HeartbeatTick();
    });
  }

  void Enqueue(Payload payload, Time stamp) {
    // After Stop() nobody runs the io_context: posting would only pile up.
    if (stopped_) return;
    // A reliable message is in the outbox (on disk, with a state directory)
    // before Send() returns: a robot killed right after raising a warning
    // still delivers it when it comes back. From the I/O thread itself (a
    // command callback answering) waiting would deadlock, and the post runs
    // before anything else that thread does anyway.
    std::shared_ptr<std::promise<void>> added;
    if (running_ && IsReliable(payload) &&
        !ioc_.get_executor().running_in_this_thread()) {
      added = std::make_shared<std::promise<void>>();
    }
    std::future<void> done;
    if (added) done = added->get_future();
    posted_++;  // Counted until Add() has it, so Flush() cannot miss it.
    net::post(ioc_, [self = shared_from_this(), p = std::move(payload), stamp,
                     added]() mutable {
      self->Add(std::move(p), stamp);
      self->posted_--;
      if (added) added->set_value();
    });
    // Bounded: a Stop() racing this call leaves the post unrun.
    if (added) done.wait_for(std::chrono::seconds(5));
  }

  void Shutdown() {
    stopped_ = true;
    net::post(ioc_, [self = shared_from_this()] {
      self->stopping_ = true;
      self->timer_.cancel();
      self->heartbeat_timer_.cancel();
      self->resolver_.cancel();
      auto conn = self->conn_;
      if (conn && self->connected_) {
        auto& ws = conn->ws;
        ws.async_close(websocket::close_code::normal,
                       [self, conn](beast::error_code) {
                         beast::error_code ignored;
                         conn->tcp().socket().close(ignored);
                       });
      } else if (conn) {
        beast::error_code ignored;
        conn->tcp().socket().close(ignored);
      }
      self->connected_ = false;
      self->guard_.reset();
    });
  }

  RobotLinkClientStats Stats() const {
    RobotLinkClientStats s;
    s.sent = sent_;
    s.dropped = dropped_;
    s.errors_received = errors_received_;
    s.connects = connects_;
    s.connected = connected_;
    s.fault_dropped = fault_dropped_;
    s.unacked = unacked_;
    s.outbox_dropped = outbox_dropped_;
    s.outbox_loaded = outbox_loaded_;
    s.auth_failures = auth_failures_;
    s.commands_received = commands_received_;
    s.storage_errors = storage_errors_;
    s.tls_verify_failures = tls_verify_failures_;
    s.boot_id = boot_id_;
    return s;
  }
  // Linked (welcomed, not just connected), nothing posted, queued, on the
  // wire or unacknowledged.
  bool Idle() const { return welcomed_ && posted_ == 0 && pending_ == 0; }

  void set_on_frame(std::function<void(const std::string&)> cb) {
    std::lock_guard<std::mutex> lock(callback_mutex_);
    on_frame_ = std::move(cb);
  }
  void set_on_command(std::function<void(const Command&)> cb) {
    std::lock_guard<std::mutex> lock(callback_mutex_);
    on_command_ = std::move(cb);
  }

  // Fault injection: see RobotLinkClient::SetLinkDown.
  void SetLinkDown(bool down) {
    net::post(ioc_, [self = shared_from_this(), down] {
      if (self->link_down_ == down) return;
      self->link_down_ = down;
      if (down) {
        CANARY_LOG(Info) << "robot " << self->options_.robot_id
                         << ": link cut (fault injection)";
        self->connected_ = false;
        self->timer_.cancel();
        if (auto conn = self->conn_) {
          beast::error_code ignored;
          conn->tcp().socket().close(ignored);
        }
        self->conn_.reset();
        self->outbox_written_ = 0;
        self->welcomed_ = false;
        self->UpdatePending();
      } else {
        CANARY_LOG(Info) << "robot " << self->options_.robot_id
                         << ": link restored (fault injection)";
        self->DoResolve();
      }
    });
  }

 private:
  enum class Lane { kControl, kReliable, kBulk };
  // A control or bulk message waiting to be written; encoded (and, for bulk,
  // numbered) only when written.
  struct Queued {
    RobotMessage message;
    std::string key;
    std::size_t bytes = 0;  // Estimate, for the bulk bound.
    std::chrono::steady_clock::time_point queued;
  };
  struct InFlight {
    Lane lane = Lane::kBulk;
    std::shared_ptr<const std::string> bytes;
    uint64_t seq = 0;  // 0 for control messages.
  };

  // One TCP (or TLS over TCP) WebSocket connection. Handlers hold it alive
  // and compare it with conn_ to know whether they belong to the current
  // connection; a stale handler only tidies up.
  struct Connection {
    // TLS when 'tls' is given (a wss:// station).
    Connection(net::io_context& ioc, ssl::context* tls)
        : ws(tls != nullptr
                 ? transport::ByteStream(transport::TlsStream(ioc, *tls))
                 : transport::ByteStream(transport::TcpStream(ioc))) {}
    beast::tcp_stream& tcp() { return ws.next_layer().next_layer(); }
    transport::TlsStream* tls() { return ws.next_layer().tls(); }
    websocket::stream<transport::ByteStream> ws;
    beast::flat_buffer read_buffer;
    std::optional<InFlight> in_flight;
    bool writing = false;
  };
  using ConnPtr = std::shared_ptr<Connection>;

  static std::size_t EstimateBytes(const Payload& p) {
    if (const auto* s = std::get_if<LaserScanMessage>(&p))
      return 300 + 10 * s->scan.ranges_m.size();
    if (const auto* f = std::get_if<StereoFrame>(&p))
      return 300 + f->left.size() + f->right.size();
    if (const auto* c = std::get_if<PointCloud>(&p))
      return 300 + c->values.size() * sizeof(float);
    return 300;
  }

  uint64_t TakeSeq() {
    if (store_ && next_seq_ > reserved_seq_) {
      // Reserve a block so a restart never reuses a number.
      reserved_seq_ = next_seq_ + kSeqBlock - 1;
      if (auto st = store_->Reserve(reserved_seq_); !st) StorageError(st);
    }
    return next_seq_++;
  }

  void StorageError(const Status& st) {
    storage_errors_++;
    CANARY_LOG(Error) << "robot " << options_.robot_id
                      << ": state directory: " << st.error().message;
  }

  Time Now() const { return options_.clock(); }

  void Add(Payload p, Time stamp) {
    RobotMessage m{{kProtocolVersion, std::string(TypeName(p)),
                    options_.robot_id, 0, stamp},
                   std::move(p)};
    if (IsReliable(m.payload)) {
      m.envelope.seq = TakeSeq();
      OutboxEntry e{m.envelope.seq,
                    std::holds_alternative<GasReading>(m.payload), Encode(m)};
      if (store_) {
        if (auto st = store_->Append(e); !st) StorageError(st);
      }
      outbox_bytes_ += e.frame.size();
      outbox_.push_back(std::move(e));
      TrimOutbox();
    } else if (!IsSequenced(m.payload)) {
      control_.push_back(
          {std::move(m), "", 0, std::chrono::steady_clock::now()});
    } else {
      Queued q{std::move(m), "", 0, std::chrono::steady_clock::now()};
      q.key = BulkKey(q.message.payload);
      q.bytes = EstimateBytes(q.message.payload);
      AddBulk(std::move(q));
    }
    UpdatePending();
    MaybeWrite();
  }

  // Newest replaces oldest: a full queue first loses an older message of the
  // same type and sensor, else its oldest message.
  void AddBulk(Queued q) {
    bulk_bytes_ += q.bytes;
    bulk_.push_back(std::move(q));
    while (bulk_.size() > options_.max_bulk_messages ||
           (bulk_bytes_ > options_.max_bulk_bytes && bulk_.size() > 1)) {
      auto victim = bulk_.begin();
      for (auto it = bulk_.begin(); it + 1 != bulk_.end(); ++it) {
        if (it->key == bulk_.back().key) {
          victim = it;
          break;
        }
      }
      bulk_bytes_ -= victim->bytes;
      bulk_.erase(victim);
      dropped_++;
    }
  }

  void TrimOutbox() {
    bool dropped_any = false;
    while (outbox_.size() > options_.max_outbox_messages ||
           (outbox_bytes_ > options_.max_outbox_bytes && outbox_.size() > 1)) {
      // The oldest gas reading goes; warnings and command states only when
      // nothing else is left. Never one that is on the wire.
      std::size_t victim = outbox_.size();
      for (std::size_t i = outbox_written_; i < outbox_.size(); ++i) {
        if (outbox_[i].droppable) {
          victim = i;
          break;
        }
      }
      // No gas reading left to give up: the outbox grows past its bound
      // rather than lose a warning or a command state.
      if (victim >= outbox_.size()) break;
      outbox_bytes_ -= outbox_[victim].frame.size();
      outbox_.erase(outbox_.begin() + static_cast<std::ptrdiff_t>(victim));
      outbox_dropped_++;
      dropped_any = true;
    }
    if (dropped_any && store_ &&
        store_->lines_in_log() > 2 * outbox_.size() + 1024) {
      if (auto st = store_->Rewrite(outbox_); !st) StorageError(st);
    }
  }

  void UpdatePending() {
    // Written but not yet acknowledged counts too: Flush() means "the
    // station has decided everything" (canary-replay --speed 0 relies on it).
    pending_ = control_.size() + outbox_.size() + bulk_.size() +
               (conn_ && conn_->writing ? 1 : 0) +
               (acked_seq_ < last_written_seq_ ? 1 : 0);
    unacked_ = outbox_.size();
  }

  void OnAck(uint64_t seq) {
    acked_seq_ = std::max(acked_seq_, seq);
    std::size_t popped = 0;
    while (!outbox_.empty() && outbox_.front().seq <= seq) {
      outbox_bytes_ -= outbox_.front().frame.size();
      outbox_.pop_front();
      popped++;
    }
    outbox_written_ -= std::min(outbox_written_, popped);
    if (popped > 0 && store_) {
      if (auto st = store_->Acked(seq, outbox_); !st) StorageError(st);
    }
    UpdatePending();
  }

  // The station's last decided seq for our boot. Normally at most what we
  // have sent; at or above our counter means our sequence went back (a state
  // directory restored from an old copy, a reservation lost to a full disk):
  // jump past it and renumber what this run numbered and has not had
  // acknowledged, or the station would take it for resends.
  void OnWelcome(uint64_t last_seq) {
    if (last_seq < next_seq_) return OnAck(last_seq);
    CANARY_LOG(Error) << "robot " << options_.robot_id
                      << ": the station has decided up to seq " << last_seq
                      << ", beyond our counter " << next_seq_
                      << "; renumbering what this run has pending";
    next_seq_ = last_seq + 1;
    bool renumbered = false;
    for (auto& e : outbox_) {
      if (e.seq < run_first_seq_) continue;  // From an earlier run: kept.
      auto m = Decode(e.frame);
      if (!m) continue;
      m->envelope.seq = TakeSeq();
      e.seq = m->envelope.seq;
      e.frame = Encode(*m);
      renumbered = true;
    }
    if (renumbered && store_) {
      if (auto st = store_->Rewrite(outbox_); !st) StorageError(st);
    }
    // Entries of earlier runs up to last_seq were decided.
    std::size_t popped = 0;
    while (!outbox_.empty() && outbox_.front().seq <= last_seq &&
           outbox_.front().seq < run_first_seq_) {
      outbox_bytes_ -= outbox_.front().frame.size();
      outbox_.pop_front();
      popped++;
    }
    outbox_written_ -= std::min(outbox_written_, popped);
    acked_seq_ = std::max(acked_seq_, last_seq);
    UpdatePending();
  }

  void HeartbeatTick() {
    heartbeat_timer_.expires_after(std::chrono::milliseconds(500));
    heartbeat_timer_.async_wait(
        [self = shared_from_this()](beast::error_code ec) {
          if (ec || self->stopping_) return;
          const double quiet_s =
              std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                            self->last_write_)
                  .count();
          const double since_heartbeat_s =
              std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                            self->last_heartbeat_)
                  .count();
          // After a quiet spell, and at least every 5 s however busy the link:
          // the station sees the robot's uptime (a reboot) either way.
          if (self->connected_ && self->control_.empty() &&
              (quiet_s >= self->options_.heartbeat_after_s ||
               since_heartbeat_s >= kHeartbeatPeriodS)) {
            self->last_heartbeat_ = std::chrono::steady_clock::now();
            const double uptime_s =
                std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                              self->started_)
                    .count();
            self->Add(Heartbeat{uptime_s}, self->Now());
          }
          self->HeartbeatTick();
        });
  }

  void DoResolve() {
    if (stopping_ || link_down_) return;
    resolver_.async_resolve(
        options_.station.host, options_.station.port,
        [self = shared_from_this()](beast::error_code ec,
                                    tcp::resolver::results_type results) {
          self->OnResolve(ec, std::move(results));
        });
  }

  void OnResolve(beast::error_code ec, tcp::resolver::results_type results) {
    if (stopping_) return;
    if (ec) return Fail(nullptr, "resolve", ec);
    auto conn = std::make_shared<Connection>(ioc_, tls_.get());
    conn_ = conn;
    conn->tcp().expires_after(ConnectTimeout());
    if (!options_.local_address.empty()) {
      const tcp::endpoint station = *results.begin();
      beast::error_code bind_ec;
      auto& socket = conn->tcp().socket();
      const auto local = net::ip::make_address(options_.local_address, bind_ec);
      if (!bind_ec) socket.open(station.protocol(), bind_ec);
      if (!bind_ec) socket.bind({local, 0}, bind_ec);
      if (bind_ec) return Fail(conn, "bind", bind_ec);
      conn->tcp().async_connect(
          station, [self = shared_from_this(), conn](beast::error_code e) {
            self->OnConnect(conn, e);
          });
      return;
    }
    conn->tcp().async_connect(
        results,
        [self = shared_from_this(), conn](
            beast::error_code e, tcp::resolver::results_type::endpoint_type) {
          self->OnConnect(conn, e);
        });
  }

  std::chrono::milliseconds ConnectTimeout() const {
    return std::chrono::milliseconds(
        static_cast<int64_t>(options_.connect_timeout_s * 1000));
  }

  void OnConnect(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) return Fail(conn, "connect", ec);
    // A warning must not sit out Nagle's algorithm (up to 40 ms) behind
    // the station's delayed ACK.
    beast::error_code nodelay_ec;
    conn->tcp().socket().set_option(tcp::no_delay(true), nodelay_ec);
    auto* tls = conn->tls();
    if (tls == nullptr) {
      conn->tcp().expires_never();
      return DoWsHandshake(conn);
    }
    // The station's certificate must name the host we asked for: a DNS name
    // (also sent as SNI) or an IP address (RFC 6066: never sent as SNI).
    SSL* ssl_handle = tls->native_handle();
    const std::string& host = options_.station.host;
    bool ok = false;
    if (IsIpAddress(host)) {
      ok = X509_VERIFY_PARAM_set1_ip_asc(SSL_get0_param(ssl_handle),
                                         host.c_str()) == 1;
    } else {
      SSL_set_hostflags(ssl_handle, X509_CHECK_FLAG_NO_PARTIAL_WILDCARDS);
      ok = SSL_set1_host(ssl_handle, host.c_str()) == 1 &&
           SSL_set_tlsext_host_name(ssl_handle, host.c_str()) == 1;
    }
    if (!ok) {
      return Fail(
          conn, "TLS setup", make_error_code(net::error::invalid_argument),
          "cannot check the certificate for '" + host + "': " + OpenSslReason(),
          LogLevel::kError);
    }
    // The connect timeout covers the TLS handshake too.
    conn->tcp().expires_after(ConnectTimeout());
    tls->async_handshake(ssl::stream_base::client, [self = shared_from_this(),
                                                    conn](beast::error_code e) {
      self->OnTlsHandshake(conn, e);
    });
  }

  void OnTlsHandshake(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) {
      const long verify = SSL_get_verify_result(conn->tls()->native_handle());
      if (verify != X509_V_OK) {
        // Not a flaky radio: this station cannot be trusted as configured.
        // Keep trying (the certificate may be fixed on the station), loudly.
        tls_verify_failures_++;
        return Fail(conn, "TLS handshake", ec,
                    ec.message() + ": " +
                        X509_verify_cert_error_string(verify) +
                        "; the station's certificate did not verify for " +
                        options_.station.host + " against " +
                        (options_.ca_file.empty()
                             ? std::string("the system's CAs (give the "
                                           "station's certificate or its CA "
                                           "as the CA file, --ca-file)")
                             : options_.ca_file),
                    LogLevel::kError);
      }
      if (ec.category() == net::error::get_ssl_category()) {
        return Fail(conn, "TLS handshake", ec,
                    ec.message() + " (does the station serve TLS on " +
                        HostAndPort(options_.station) + "?)");
      }
      return Fail(conn, "TLS handshake", ec);
    }
    conn->tcp().expires_never();
    DoWsHandshake(conn);
  }

  void DoWsHandshake(const ConnPtr& conn) {
    auto timeouts =
        websocket::stream_base::timeout::suggested(beast::role_type::client);
    // Pings keep NATs and the station's idle timer happy, and reveal a dead
    // link.
    timeouts.idle_timeout = std::chrono::seconds(10);
    timeouts.keep_alive_pings = true;
    auto& ws = conn->ws;
    ws.set_option(timeouts);
    ws.read_message_max(1 << 20);
    ws.async_handshake(HostAndPort(options_.station), options_.station.path,
                       [self = shared_from_this(), conn](beast::error_code e) {
                         self->OnHandshake(conn, e);
                       });
  }

  void OnHandshake(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) return Fail(conn, "handshake", ec);
    connected_ = true;
    welcomed_ = false;
    connects_++;
    CANARY_LOG(Info) << "robot " << options_.robot_id << ": connected to "
                     << FormatWsUrl(options_.station);
    // Hello goes first on every connection. Control messages of a dead link
    // are stale; reliable ones not acknowledged go again, in order (the
    // station drops those it has).
    control_.clear();
    Hello hello = options_.hello;
    hello.boot_id = boot_id_;
    control_.push_back(
        {{{kProtocolVersion, "hello", options_.robot_id, 0, Now()},
          std::move(hello)},
         "",
         0,
         std::chrono::steady_clock::now()});
    outbox_written_ = 0;
    // Bulk written on the dead link is gone either way; only what this link
    // carries needs the station's ack.
    last_written_seq_ = 0;
    acked_seq_ = 0;
    DoRead(conn);
    MaybeWrite();
  }

  void DoRead(const ConnPtr& conn) {
    auto& ws = conn->ws;
    ws.async_read(conn->read_buffer, [self = shared_from_this(), conn](
                                         beast::error_code ec, std::size_t) {
      self->OnRead(conn, ec);
    });
  }

  void OnRead(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) return Fail(conn, "read", ec);
    const Time received = Now();
    const std::string text = beast::buffers_to_string(conn->read_buffer.data());
    conn->read_buffer.consume(conn->read_buffer.size());
    auto frame = DecodeStationFrame(text);
    if (!frame) {
      CANARY_LOG(Warning) << "robot " << options_.robot_id
                          << ": unreadable station frame ("
                          << frame.error().message << ")";
    } else if (const auto* ack = std::get_if<Ack>(&*frame)) {
      OnAck(ack->seq);
    } else if (const auto* welcome = std::get_if<Welcome>(&*frame)) {
      // Backoff restarts only once the station took us (a refused token
      // keeps backing off).
      failures_in_a_row_ = 0;
      OnWelcome(welcome->last_seq);
      welcomed_ = true;  // MaybeWrite below sends what waited for this.
    } else if (const auto* sync = std::get_if<TimeSync>(&*frame)) {
      // t3 is filled in when the reply is written.
      control_.push_back(
          {{{kProtocolVersion, "time_reply", options_.robot_id, 0, received},
            TimeReply{sync->t1_s, ToUnixSeconds(received), 0}},
           "",
           0,
           std::chrono::steady_clock::now()});
    } else if (const auto* error = std::get_if<ErrorFrame>(&*frame)) {
      errors_received_++;
      if (error->error.code == "auth_failed") {
        auth_failures_++;
        CANARY_LOG(Error) << "robot " << options_.robot_id
                          << ": the station refused our token ("
                          << error->error.message << ")";
      } else {
        CANARY_LOG(Warning)
            << "robot " << options_.robot_id << ": station error "
            << error->error.code << ": " << error->error.message;
      }
    } else if (const auto* command = std::get_if<Command>(&*frame)) {
      commands_received_++;
      std::lock_guard<std::mutex> lock(callback_mutex_);
      if (on_command_) on_command_(*command);
    }
    {
      std::lock_guard<std::mutex> lock(callback_mutex_);
      if (on_frame_) on_frame_(text);
    }
    DoRead(conn);
    MaybeWrite();
  }

  // The next frame to write, by lane priority, or nullopt.
  std::optional<InFlight> Next() {
    if (!control_.empty()) {
      RobotMessage m = std::move(control_.front().message);
      control_.pop_front();
      if (auto* reply = std::get_if<TimeReply>(&m.payload))
        reply->t3_s = std::max(reply->t2_s, ToUnixSeconds(Now()));
      return InFlight{Lane::kControl,
                      std::make_shared<const std::string>(Encode(m)), 0};
    }
    // Nothing but control frames before the station's welcome: until then
    // the link is unauthenticated and takes only small frames.
    if (!welcomed_) return std::nullopt;
    if (outbox_written_ < outbox_.size()) {
      const auto& e = outbox_[outbox_written_++];
      return InFlight{Lane::kReliable,
                      std::make_shared<const std::string>(e.frame), e.seq};
    }
    const auto now = std::chrono::steady_clock::now();
    while (!bulk_.empty()) {
      Queued q = std::move(bulk_.front());
      bulk_.pop_front();
      bulk_bytes_ -= q.bytes;
      if (std::chrono::duration<double>(now - q.queued).count() >
          options_.max_bulk_age_s) {
        dropped_++;  // Stale: the robot has moved on.
        continue;
      }
      // A lossy radio: some bulk messages never make it. (Over one WebSocket
      // a lost frame means a lost link, so reliable messages meet loss as
      // link cuts.)
      if (options_.drop_probability > 0 &&
          fault_uniform_(fault_rng_) < options_.drop_probability) {
        fault_dropped_++;
        continue;
      }
      q.message.envelope.seq = TakeSeq();
      return InFlight{Lane::kBulk,
                      std::make_shared<const std::string>(Encode(q.message)),
                      q.message.envelope.seq};
    }
    return std::nullopt;
  }

  void MaybeWrite() {
    auto conn = conn_;
    if (!connected_ || !conn || conn->writing) return;
    auto next = Next();
    if (!next) {
      UpdatePending();
      return;
    }
    conn->writing = true;
    last_written_seq_ = std::max(last_written_seq_, next->seq);
    conn->in_flight = std::move(next);
    const auto& bytes = *conn->in_flight->bytes;
    const bool text =
        bytes.size() < 4 || std::memcmp(bytes.data(), kBinaryMagic, 4) != 0;
    last_write_ = std::chrono::steady_clock::now();
    UpdatePending();
    auto& ws = conn->ws;
    ws.text(text);
    ws.async_write(net::buffer(bytes), [self = shared_from_this(), conn](
                                           beast::error_code ec, std::size_t) {
      self->OnWrite(conn, ec);
    });
  }

  void OnWrite(const ConnPtr& conn, beast::error_code ec) {
    conn->writing = false;
    conn->in_flight.reset();
    if (ec) {
      // A reliable frame goes again on the next connection (all unacked ones
      // do); control and bulk frames are not worth resending.
      UpdatePending();
      if (conn == conn_) Fail(conn, "write", ec);
      return;
    }
    if (conn != conn_) return;  // Written before that link died.
    sent_++;
    UpdatePending();
    MaybeWrite();
  }

  // The current connection failed: close it (outstanding handlers of it then
  // complete and see they are stale) and try again after a pause.
  // 'reason' replaces the error's own message in the log when given.
  void Fail(const ConnPtr& conn, const char* what, beast::error_code ec,
            const std::string& reason = "",
            LogLevel level = LogLevel::kWarning) {
    connected_ = false;
    welcomed_ = false;
    if (conn == conn_) outbox_written_ = 0;  // All of it goes again.
    if (stopping_) return;
    // Exponential backoff with jitter, so a fleet that lost the station at
    // the same moment does not come back in lockstep.
    const double base_s = std::min(
        options_.max_reconnect_delay_s,
        options_.reconnect_delay_s * std::pow(2.0, failures_in_a_row_));
    failures_in_a_row_ = std::min(failures_in_a_row_ + 1, 20);
    const double delay_s = base_s * (0.8 + 0.4 * fault_uniform_(jitter_rng_));
    if (ec != net::error::operation_aborted) {
      std::ostringstream line;
      line << "robot " << options_.robot_id << ": " << what << " with "
           << FormatWsUrl(options_.station) << " failed ("
           << (reason.empty() ? ec.message() : reason) << "); retrying in "
           << std::round(delay_s * 10) / 10 << " s";
      LogLine(level, line.str());
    }
    if (conn) {
      beast::error_code ignored;
      conn->tcp().socket().close(ignored);
    }
    conn_.reset();
    UpdatePending();
    timer_.expires_after(
        std::chrono::milliseconds(static_cast<int64_t>(delay_s * 1000)));
    timer_.async_wait([self = shared_from_this()](beast::error_code e) {
      if (e || self->stopping_) return;
      self->DoResolve();
    });
  }

  static constexpr uint64_t kSeqBlock = 4096;
  static constexpr double kHeartbeatPeriodS = 5.0;

  RobotLinkClientOptions options_;
  // For a wss:// station (else null); outlives the I/O context and every
  // connection in it.
  std::unique_ptr<ssl::context> tls_;
  net::io_context ioc_;
  tcp::resolver resolver_;
  net::steady_timer timer_;
  net::steady_timer heartbeat_timer_;
  net::executor_work_guard<net::io_context::executor_type> guard_;
  ConnPtr conn_;
  std::optional<OutboxStore> store_;

  std::deque<Queued> control_;
  std::deque<OutboxEntry> outbox_;  // Reliable, unacknowledged, seq order.
  std::size_t outbox_written_ = 0;  // Its prefix written on this connection.
  std::size_t outbox_bytes_ = 0;
  std::deque<Queued> bulk_;
  std::size_t bulk_bytes_ = 0;
  uint64_t next_seq_ = 1;
  uint64_t reserved_seq_ = 0;
  uint64_t last_written_seq_ = 0;  // On this connection.
  uint64_t run_first_seq_ = 1;     // The first seq this process numbered.
  uint64_t acked_seq_ = 0;         // Highest ack on this connection.
  std::string boot_id_;
  const std::chrono::steady_clock::time_point started_ =
      std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_write_ = started_;
  std::chrono::steady_clock::time_point last_heartbeat_ = started_;
  bool stopping_ = false;
  bool link_down_ = false;
  int failures_in_a_row_ = 0;
  std::mt19937_64 jitter_rng_{
      std::hash<std::string>()(options_.robot_id) ^
      static_cast<uint64_t>(
          std::chrono::steady_clock::now().time_since_epoch().count())};
  std::mt19937_64 fault_rng_{options_.fault_seed};
  std::uniform_real_distribution<double> fault_uniform_{0.0, 1.0};
  std::atomic<bool> connected_{false};
  std::atomic<bool> welcomed_{false};  // On the current connection.
  std::atomic<std::size_t> posted_{0};
  std::atomic<bool> stopped_{false};
  std::atomic<bool> running_{false};  // The I/O thread was started.
  std::atomic<uint64_t> sent_{0}, dropped_{0}, errors_received_{0},
      connects_{0}, fault_dropped_{0}, outbox_dropped_{0}, outbox_loaded_{0},
      auth_failures_{0}, commands_received_{0}, storage_errors_{0},
      tls_verify_failures_{0};
  std::atomic<std::size_t> unacked_{0};
  std::atomic<std::size_t> pending_{0};
  std::mutex callback_mutex_;
  std::function<void(const std::string&)> on_frame_;
  std::function<void(const Command&)> on_command_;
};

RobotLinkClient::RobotLinkClient(RobotLinkClientOptions options)
    : impl_(std::make_shared<Impl>(std::move(options))) {}

RobotLinkClient::~RobotLinkClient() { Stop(); }

Status RobotLinkClient::Start() {
  if (thread_.joinable()) return OkStatus();
  if (auto st = impl_->Open(); !st) return st;
  impl_->Begin();
  thread_ = std::thread([impl = impl_] {
    try {
      while (true) {
        try {
          impl->ioc().run();
          break;
        } catch (const std::exception& e) {
          CANARY_LOG(Error) << "robot link client handler failed: " << e.what();
        }
      }
    } catch (const std::exception& e) {
      CANARY_LOG(Error) << "robot link client stopped: " << e.what();
    }
  });
  return OkStatus();
}

void RobotLinkClient::SetLinkDown(bool down) { impl_->SetLinkDown(down); }

void RobotLinkClient::Send(Payload payload, Time stamp) {
  impl_->Enqueue(std::move(payload), stamp);
}

bool RobotLinkClient::Flush(double timeout_s) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  // A short grace so messages posted just before are counted.
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  while (std::chrono::steady_clock::now() < deadline) {
    if (impl_->Idle()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return impl_->Idle();
}

void RobotLinkClient::Stop() {
  if (!thread_.joinable()) return;
  impl_->Shutdown();
  thread_.join();
}

RobotLinkClientStats RobotLinkClient::stats() const { return impl_->Stats(); }

void RobotLinkClient::set_on_station_frame(
    std::function<void(const std::string&)> callback) {
  impl_->set_on_frame(std::move(callback));
}

void RobotLinkClient::set_on_command(
    std::function<void(const Command&)> callback) {
  impl_->set_on_command(std::move(callback));
}

}  // namespace canary::robot_link
