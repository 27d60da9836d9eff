#include "robot-link/transport/byte_stream.h"

#include <array>
#include <boost/asio/bind_executor.hpp>
#include <boost/beast/core/stream_traits.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <boost/beast/websocket/teardown.hpp>
#include <memory>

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

namespace {

// Beast 1.74's TCP teardown reads one chunk and stops: its loop tests the
// coroutine's byte count, which its synchronous read never sets (fixed in
// later Beast). A peer still sending, say the rest of a frame over the
// limit that made the station close, then gets a reset instead of the
// close frame (1009) before it. This teardown reads on until the peer
// closes, for at most kDrainTimeout and kDrainMaxBytes, then closes.
constexpr auto kDrainTimeout = std::chrono::seconds(5);
constexpr std::size_t kDrainMaxBytes = std::size_t{64} << 20;

class TcpDrain : public std::enable_shared_from_this<TcpDrain> {
 public:
  TcpDrain(TcpStream& tcp, beast::role_type role, ByteStream::executor_type ex,
           DoneHandler handler)
      : tcp_(tcp),
        role_(role),
        ex_(std::move(ex)),
        handler_(std::move(handler)) {}

  void Start() {
    beast::error_code ignored;
    if (role_ == beast::role_type::server)
      tcp_.socket().shutdown(net::socket_base::shutdown_send, ignored);
    tcp_.expires_after(kDrainTimeout);
    Read();
  }

 private:
  void Read() {
    tcp_.async_read_some(
        net::buffer(buffer_),
        net::bind_executor(ex_, [self = shared_from_this()](
                                    beast::error_code ec, std::size_t n) {
          self->OnRead(ec, n);
        }));
  }
  void OnRead(beast::error_code ec, std::size_t n) {
    drained_ += n;
    if (!ec && drained_ < kDrainMaxBytes) return Read();
    beast::error_code ignored;
    tcp_.expires_never();
    if (role_ == beast::role_type::client)
      tcp_.socket().shutdown(net::socket_base::shutdown_send, ignored);
    tcp_.socket().close(ignored);
    // The peer's end (EOF) or our patience's is the normal end of it.
    if (ec == net::error::eof || ec == beast::error::timeout) ec = {};
    handler_(ec);
  }

  TcpStream& tcp_;
  beast::role_type role_;
  ByteStream::executor_type ex_;
  DoneHandler handler_;
  std::array<char, 16 * 1024> buffer_{};
  std::size_t drained_ = 0;
};

}  // namespace

void ByteStream::StartTeardown(beast::role_type role, executor_type ex,
                               DoneHandler handler) {
  if (tls_) {
    auto bound = net::bind_executor(std::move(ex), std::move(handler));
    using beast::websocket::async_teardown;
    async_teardown(role, *tls_, std::move(bound));
  } else {
    std::make_shared<TcpDrain>(*tcp_, role, std::move(ex), std::move(handler))
        ->Start();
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
