#include "robot-link/client/robot_link_client.h"

#include <algorithm>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <random>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"

namespace canary::robot_link {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

Result<WsUrl> ParseWsUrl(std::string_view url) {
  constexpr std::string_view kScheme = "ws://";
  if (url.substr(0, kScheme.size()) != kScheme) {
    return MakeError("bad_url", "station URL must start with ws://");
  }
  std::string_view rest = url.substr(kScheme.size());
  WsUrl out{"", "80", "/robot"};
  const auto slash = rest.find('/');
  std::string_view authority = rest.substr(0, slash);
  if (slash != std::string_view::npos && slash + 1 < rest.size()) {
    out.path = std::string(rest.substr(slash));
  }
  const auto colon = authority.rfind(':');
  if (colon != std::string_view::npos) {
    out.port = std::string(authority.substr(colon + 1));
    authority = authority.substr(0, colon);
    if (out.port.empty() ||
        out.port.find_first_not_of("0123456789") != std::string::npos) {
      return MakeError("bad_url", "bad port in station URL");
    }
  }
  if (authority.empty()) return MakeError("bad_url", "no host in station URL");
  out.host = std::string(authority);
  return out;
}

class RobotLinkClient::Impl : public std::enable_shared_from_this<Impl> {
 public:
  explicit Impl(RobotLinkClientOptions options)
      : options_(std::move(options)),
        resolver_(ioc_),
        timer_(ioc_),
        guard_(ioc_.get_executor()) {}

  net::io_context& ioc() { return ioc_; }

  void Begin() {
    net::post(ioc_, [self = shared_from_this()] { self->DoResolve(); });
  }

  void Enqueue(Payload payload, Time stamp) {
    // After Stop() nobody runs the io_context: posting would only pile up.
    if (stopped_) return;
    net::post(ioc_, [self = shared_from_this(), p = std::move(payload),
                     stamp]() mutable {
      const bool reliable = IsReliable(p);
      RobotMessage m{{kProtocolVersion, std::string(TypeName(p)),
                      self->options_.robot_id, self->next_seq_++, stamp},
                     std::move(p)};
      Outgoing out{m.envelope.seq, reliable,
                   std::make_shared<const std::string>(Encode(m))};
      if (reliable) {
        // Kept until the station acknowledges it, across reconnects.
        if (self->outbox_.size() >= kMaxOutbox) {
          self->outbox_.pop_front();
          self->outbox_dropped_++;
        }
        self->outbox_.push_back(out);
      }
      self->queue_.push_back(std::move(out));
      // Full: bulk data goes, oldest first; reliable messages stay (the
      // outbox bounds them).
      if (self->queue_.size() > self->options_.max_queued_messages) {
        for (auto it = self->queue_.begin(); it != self->queue_.end(); ++it) {
          if (!it->reliable) {
            self->queue_.erase(it);
            self->dropped_++;
            break;
          }
        }
      }
      self->UpdatePending();
      self->MaybeWrite();
    });
  }

  void Shutdown() {
    stopped_ = true;
    net::post(ioc_, [self = shared_from_this()] {
      self->stopping_ = true;
      self->timer_.cancel();
      self->resolver_.cancel();
      auto conn = self->conn_;
      if (conn && self->connected_) {
        conn->ws.async_close(
            websocket::close_code::normal, [self, conn](beast::error_code) {
              beast::error_code ignored;
              beast::get_lowest_layer(conn->ws).socket().close(ignored);
            });
      } else if (conn) {
        beast::error_code ignored;
        beast::get_lowest_layer(conn->ws).socket().close(ignored);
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
    return s;
  }
  bool Idle() const { return connected_ && pending_ == 0; }

  void set_on_frame(std::function<void(const std::string&)> cb) {
    std::lock_guard<std::mutex> lock(callback_mutex_);
    on_frame_ = std::move(cb);
  }

 private:
  // One TCP/WebSocket connection. Handlers hold it alive and compare it with
  // conn_ to know whether they belong to the current connection; a stale
  // handler only tidies up.
  struct Outgoing {
    uint64_t seq = 0;  // 0 for hello.
    bool reliable = false;
    std::shared_ptr<const std::string> text;
  };
  static constexpr std::size_t kMaxOutbox = 65536;

  struct Connection {
    explicit Connection(net::io_context& ioc) : ws(ioc) {}
    websocket::stream<beast::tcp_stream> ws;
    beast::flat_buffer read_buffer;
    std::optional<Outgoing> in_flight;
    bool writing = false;
  };
  using ConnPtr = std::shared_ptr<Connection>;

  void UpdatePending() {
    // Written but unacknowledged reliable messages count: Flush() waits for
    // the station to have them.
    // The outbox is in seq order: count the written ones by bisection, not
    // a scan (this runs for every message, and an outage fills the outbox).
    const uint64_t first_queued = FirstQueuedSeq();
    const auto written_end = std::lower_bound(
        outbox_.begin(), outbox_.end(), first_queued,
        [](const Outgoing& o, uint64_t seq) { return o.seq < seq; });
    const auto unacked_written =
        static_cast<std::size_t>(written_end - outbox_.begin());
    pending_ =
        queue_.size() + (conn_ && conn_->writing ? 1 : 0) + unacked_written;
    unacked_ = outbox_.size();
  }

  // (Public: the client's fault injection.)
 public:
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
          beast::get_lowest_layer(conn->ws).socket().close(ignored);
        }
        self->conn_.reset();
        self->UpdatePending();
      } else {
        CANARY_LOG(Info) << "robot " << self->options_.robot_id
                         << ": link restored (fault injection)";
        self->DoResolve();
      }
    });
  }

 private:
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
    auto conn = std::make_shared<Connection>(ioc_);
    conn_ = conn;
    beast::get_lowest_layer(conn->ws).expires_after(std::chrono::milliseconds(
        static_cast<int64_t>(options_.connect_timeout_s * 1000)));
    beast::get_lowest_layer(conn->ws).async_connect(
        results,
        [self = shared_from_this(), conn](
            beast::error_code e, tcp::resolver::results_type::endpoint_type) {
          self->OnConnect(conn, e);
        });
  }

  void OnConnect(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) return Fail(conn, "connect", ec);
    beast::get_lowest_layer(conn->ws).expires_never();
    auto timeouts =
        websocket::stream_base::timeout::suggested(beast::role_type::client);
    // Pings keep NATs and the station's idle timer happy, and reveal a dead
    // link.
    timeouts.idle_timeout = std::chrono::seconds(10);
    timeouts.keep_alive_pings = true;
    conn->ws.set_option(timeouts);
    conn->ws.async_handshake(
        options_.station.host + ":" + options_.station.port,
        options_.station.path,
        [self = shared_from_this(), conn](beast::error_code e) {
          self->OnHandshake(conn, e);
        });
  }

  void OnHandshake(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) return Fail(conn, "handshake", ec);
    connected_ = true;
    connects_++;
    failures_in_a_row_ = 0;
    CANARY_LOG(Info) << "robot " << options_.robot_id << ": connected to ws://"
                     << options_.station.host << ":" << options_.station.port
                     << options_.station.path;
    // Hello goes first on every connection, ahead of anything queued.
    RobotMessage hello{
        {kProtocolVersion, "hello", options_.robot_id, 0, hello_stamp()},
        options_.hello};
    std::get<Hello>(hello.payload).boot_id = boot_id_;
    // Reliable messages written on an earlier link but not acknowledged go
    // again, in order, before anything newer; the station drops those it has.
    // A hello left from a link that died before sending it is stale.
    std::erase_if(queue_, [](const Outgoing& o) { return o.seq == 0; });
    const uint64_t first_queued = FirstQueuedSeq();
    for (auto it = outbox_.rbegin(); it != outbox_.rend(); ++it) {
      if (it->seq < first_queued) queue_.push_front(*it);
    }
    queue_.push_front(
        Outgoing{0, false, std::make_shared<const std::string>(Encode(hello))});
    DoRead(conn);
    MaybeWrite();
  }

  Time hello_stamp() const {
    return std::chrono::time_point_cast<std::chrono::nanoseconds>(
        std::chrono::system_clock::now());
  }

  void DoRead(const ConnPtr& conn) {
    conn->ws.async_read(
        conn->read_buffer,
        [self = shared_from_this(), conn](beast::error_code ec, std::size_t) {
          self->OnRead(conn, ec);
        });
  }

  void OnRead(const ConnPtr& conn, beast::error_code ec) {
    if (conn != conn_) return;
    if (ec) return Fail(conn, "read", ec);
    const std::string frame =
        beast::buffers_to_string(conn->read_buffer.data());
    conn->read_buffer.consume(conn->read_buffer.size());
    if (auto ack = DecodeAck(frame)) {
      while (!outbox_.empty() && outbox_.front().seq <= *ack)
        outbox_.pop_front();
      UpdatePending();
    } else if (frame.find("\"type\":\"error\"") != std::string::npos) {
      errors_received_++;
      CANARY_LOG(Warning) << "robot " << options_.robot_id << ": station error "
                          << frame;
    }
    {
      std::lock_guard<std::mutex> lock(callback_mutex_);
      if (on_frame_) on_frame_(frame);
    }
    DoRead(conn);
  }

  void MaybeWrite() {
    auto conn = conn_;
    // A lossy radio: some messages never make it (never the hello, which
    // opens every connection).
    // Over one WebSocket a lost frame means a lost link, so only bulk data is
    // thrown away here; reliable messages meet loss as link cuts.
    while (options_.drop_probability > 0 && queue_.size() > 1 && connected_ &&
           conn && !conn->writing && !queue_.front().reliable &&
           queue_.front().seq != 0 &&
           fault_uniform_(fault_rng_) < options_.drop_probability) {
      queue_.pop_front();
      fault_dropped_++;
    }
    if (!connected_ || !conn || conn->writing || queue_.empty()) return;
    conn->writing = true;
    conn->in_flight = std::move(queue_.front());
    queue_.pop_front();
    conn->ws.text(true);
    conn->ws.async_write(
        net::buffer(*conn->in_flight->text),
        [self = shared_from_this(), conn](beast::error_code ec, std::size_t) {
          self->OnWrite(conn, ec);
        });
  }

  void OnWrite(const ConnPtr& conn, beast::error_code ec) {
    conn->writing = false;
    auto frame = std::move(conn->in_flight);
    conn->in_flight.reset();
    if (ec) {
      // It may not have arrived: send it again on the next connection. The
      // station drops it by sequence number if it had. (A hello is made anew.)
      if (frame && frame->seq != 0 && !stopping_) queue_.push_front(*frame);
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
  void Fail(const ConnPtr& conn, const char* what, beast::error_code ec) {
    connected_ = false;
    if (stopping_) return;
    // Exponential backoff with jitter, so a fleet that lost the station at
    // the same moment does not come back in lockstep.
    const double base_s = std::min(
        options_.max_reconnect_delay_s,
        options_.reconnect_delay_s * std::pow(2.0, failures_in_a_row_));
    failures_in_a_row_ = std::min(failures_in_a_row_ + 1, 20);
    const double delay_s = base_s * (0.8 + 0.4 * fault_uniform_(jitter_rng_));
    if (ec != net::error::operation_aborted) {
      CANARY_LOG(Warning) << "robot " << options_.robot_id << ": " << what
                          << " failed (" << ec.message() << "); retrying in "
                          << std::round(delay_s * 10) / 10 << " s";
    }
    if (conn) {
      beast::error_code ignored;
      beast::get_lowest_layer(conn->ws).socket().close(ignored);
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

  RobotLinkClientOptions options_;
  net::io_context ioc_;
  tcp::resolver resolver_;
  net::steady_timer timer_;
  net::executor_work_guard<net::io_context::executor_type> guard_;
  ConnPtr conn_;
  // The lowest seq not yet written. The queue is in seq order behind at most
  // one hello (seq 0) at its front, and the frame on the wire precedes it.
  uint64_t FirstQueuedSeq() const {
    if (conn_ && conn_->in_flight && conn_->in_flight->seq != 0) {
      return conn_->in_flight->seq;
    }
    for (const auto& o : queue_) {
      if (o.seq != 0) return o.seq;
    }
    return UINT64_MAX;
  }

  std::deque<Outgoing> queue_;
  std::deque<Outgoing> outbox_;  // Reliable, unacknowledged, in seq order.
  uint64_t next_seq_ = 1;
  // Identifies this client instance, so the station can tell a reconnect
  // (sequence continues) from a restart (sequence starts over).
  const std::string boot_id_ = std::to_string(
      std::chrono::system_clock::now().time_since_epoch().count());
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
  std::atomic<bool> stopped_{false};
  std::atomic<uint64_t> sent_{0}, dropped_{0}, errors_received_{0},
      connects_{0}, fault_dropped_{0}, outbox_dropped_{0};
  std::atomic<std::size_t> unacked_{0};
  std::atomic<std::size_t> pending_{0};
  std::mutex callback_mutex_;
  std::function<void(const std::string&)> on_frame_;
};

RobotLinkClient::RobotLinkClient(RobotLinkClientOptions options)
    : impl_(std::make_shared<Impl>(std::move(options))) {}

RobotLinkClient::~RobotLinkClient() { Stop(); }

void RobotLinkClient::Start() {
  if (thread_.joinable()) return;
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

}  // namespace canary::robot_link
