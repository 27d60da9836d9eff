#include "robot-link/transport/byte_stream.h"

#include <boost/asio/bind_executor.hpp>
#include <boost/beast/core/stream_traits.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <boost/beast/websocket/teardown.hpp>

namespace canary::transport {

namespace net = boost::asio;
namespace beast = boost::beast;

ByteStream::ByteStream(TcpStream&& tcp)
    : tcp_(std::make_unique<TcpStream>(std::move(tcp))) {}

ByteStream::ByteStream(net::ip::tcp::socket&& socket)
    : tcp_(std::make_unique<TcpStream>(std::move(socket))) {}

ByteStream::ByteStream(net::ip::tcp::socket&& socket,
                       net::ssl::context& context)
    : tls_(std::make_unique<TlsStream>(std::move(socket), context)) {}

ByteStream::ByteStream(TlsStream&& tls)
    : tls_(std::make_unique<TlsStream>(std::move(tls))) {}

ByteStream::ByteStream(ByteStream&&) noexcept = default;
ByteStream& ByteStream::operator=(ByteStream&&) noexcept = default;
ByteStream::~ByteStream() = default;

ByteStream::executor_type ByteStream::get_executor() noexcept {
  return next_layer().get_executor();
}

TcpStream& ByteStream::next_layer() noexcept {
  return tls_ ? tls_->next_layer() : *tcp_;
}

TlsStream* ByteStream::tls() noexcept { return tls_.get(); }

std::optional<net::ip::tcp::endpoint> ByteStream::RemoteEndpoint() {
  beast::error_code ec;
  const auto ep = next_layer().socket().remote_endpoint(ec);
  if (ec) return std::nullopt;
  return ep;
}

std::string ByteStream::Remote() {
  const auto ep = RemoteEndpoint();
  return ep ? ep->address().to_string() + ":" + std::to_string(ep->port())
            : "?";
}

std::string ByteStream::RemoteAddress() {
  const auto ep = RemoteEndpoint();
  return ep ? ep->address().to_string() : "";
}

// The only instantiations of the TCP and TLS operations: one handler type
// (the erased handler bound to the caller's executor) and one buffer type
// each way.
void ByteStream::StartRead(net::mutable_buffer buffer, executor_type ex,
                           IoHandler handler) {
  auto bound = net::bind_executor(std::move(ex), std::move(handler));
  if (tls_) {
    tls_->async_read_some(buffer, std::move(bound));
  } else {
    tcp_->async_read_some(buffer, std::move(bound));
  }
}

void ByteStream::StartWrite(const WriteBuffers& buffers, executor_type ex,
                            IoHandler handler) {
  auto bound = net::bind_executor(std::move(ex), std::move(handler));
  if (tls_) {
    tls_->async_write_some(buffers, std::move(bound));
  } else {
    tcp_->async_write_some(buffers, std::move(bound));
  }
}

void ByteStream::StartTeardown(beast::role_type role, executor_type ex,
                               DoneHandler handler) {
  auto bound = net::bind_executor(std::move(ex), std::move(handler));
  using beast::websocket::async_teardown;
  if (tls_) {
    async_teardown(role, *tls_, std::move(bound));
  } else {
    async_teardown(role, *tcp_, std::move(bound));
  }
}

void ByteStream::Teardown(beast::role_type role, beast::error_code& ec) {
  using beast::websocket::teardown;
  if (tls_) {
    teardown(role, *tls_, ec);
  } else {
    teardown(role, *tcp_, ec);
  }
}

void teardown(beast::role_type role, ByteStream& stream,
              beast::error_code& ec) {
  stream.Teardown(role, ec);
}

}  // namespace canary::transport
