#include "server/net/listener.h"

#include <array>
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>

#include "common/logging.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
using tcp = net::ip::tcp;

Listener::Listener(net::io_context& ioc,
                   std::shared_ptr<const HttpContext> context)
    : ioc_(ioc),
      acceptor_(net::make_strand(ioc)),
      retry_timer_(acceptor_.get_executor()),
      context_(std::move(context)) {}

Result<std::shared_ptr<Listener>> Listener::Create(
    net::io_context& ioc, const tcp::endpoint& endpoint,
    std::shared_ptr<const HttpContext> context) {
  std::shared_ptr<Listener> l(new Listener(ioc, std::move(context)));
  beast::error_code ec;
  auto fail = [&](const char* what) {
    return MakeError("listen_failed", std::string(what) + " " +
                                          endpoint.address().to_string() + ":" +
                                          std::to_string(endpoint.port()) +
                                          ": " + ec.message());
  };
  l->acceptor_.open(endpoint.protocol(), ec);
  if (ec) return fail("open");
  l->acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (ec) return fail("set_option");
  l->acceptor_.bind(endpoint, ec);
  if (ec) return fail("bind");
  l->acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec) return fail("listen");
  l->port_ = l->acceptor_.local_endpoint(ec).port();
  return l;
}

void Listener::Run() { DoAccept(); }

void Listener::Stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor_.close(ec);
    self->retry_timer_.cancel();
  });
}

void Listener::DoAccept() {
  acceptor_.async_accept(
      net::make_strand(ioc_),
      beast::bind_front_handler(&Listener::OnAccept, shared_from_this()));
}

void Listener::OnAccept(beast::error_code ec, tcp::socket socket) {
  if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
  if (ec) {
    // Out of file descriptors and the like: the listening socket stays
    // readable, so pause instead of spinning.
    CANARY_LOG(Warning) << "accept failed: " << ec.message()
                        << "; retrying in 0.5 s";
    retry_timer_.expires_after(std::chrono::milliseconds(500));
    retry_timer_.async_wait([self = shared_from_this()](beast::error_code e) {
      if (!e) self->DoAccept();
    });
    return;
  }
  beast::error_code remote_ec;
  const auto remote = socket.remote_endpoint(remote_ec);
  const std::string address =
      remote_ec ? std::string() : remote.address().to_string();
  auto slot = context_->connections->TryAcquire(address);
  if (!slot) {
    Refuse(std::move(socket), address);
    return DoAccept();
  }
  // Small frames (acks, alarms, gas readings) must not wait for Nagle's
  // algorithm to meet the peer's delayed ACK: that is 40 ms per frame.
  beast::error_code nodelay_ec;
  socket.set_option(tcp::no_delay(true), nodelay_ec);
  std::make_shared<HttpSession>(std::move(socket), context_, std::move(slot))
      ->Run();
  DoAccept();
}

void Listener::Refuse(tcp::socket socket, const std::string& address) {
  // One non-blocking write of a fixed answer: a refused peer gets no session,
  // no buffer and no timer. Over TLS it cannot read this; it sees a close.
  static constexpr std::string_view kBusy =
      "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\n"
      "Retry-After: 10\r\nConnection: close\r\nContent-Length: 22\r\n\r\n"
      "too many connections\r\n";
  beast::error_code ec;
  socket.non_blocking(true, ec);
  // Closing with unread bytes resets the connection, and the peer may lose
  // the answer: take what has arrived (a request line, usually) first.
  std::array<char, 16384> scratch;
  socket.receive(net::buffer(scratch), 0, ec);
  if (!context_->tls)
    socket.send(net::buffer(kBusy.data(), kBusy.size()), 0, ec);
  socket.shutdown(tcp::socket::shutdown_both, ec);
  socket.close(ec);
  const auto now = std::chrono::steady_clock::now();
  if (now - last_refusal_log_ >= std::chrono::seconds(10)) {
    last_refusal_log_ = now;
    CANARY_LOG(Warning) << "refusing connections from " << address
                        << ": the limit per address ("
                        << context_->connections->max_per_address()
                        << ") or in all (" << context_->connections->max_total()
                        << ", " << context_->connections->open()
                        << " open) is reached; "
                        << context_->connections->refused()
                        << " refused so far";
  }
}

}  // namespace canary::server
