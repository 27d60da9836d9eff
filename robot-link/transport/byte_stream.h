// A connection's byte stream, plain TCP or TLS, behind one type. The
// station serves both kinds on one port and the robot-side client speaks
// both; with Beast's stream types used directly, every HTTP and WebSocket
// operation was compiled twice (once per kind) and, under TLS, once more per
// buffer sequence type. ByteStream is an AsyncStream for Beast's http:: and
// websocket:: algorithms that hands each read and write to the TCP or TLS
// stream inside through one handler type, compiled once in byte_stream.cc.
//
// Semantics are those of the stream inside: async_read_some and
// async_write_some transfer some bytes (the first non-empty buffer of a read,
// the first kMaxWriteBuffers buffers of a write), and completion handlers run
// on their associated executor (the session's strand), as Asio requires.
#ifndef CANARY_ROBOT_LINK_TRANSPORT_BYTE_STREAM_H_
#define CANARY_ROBOT_LINK_TRANSPORT_BYTE_STREAM_H_

#include <array>
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/associated_executor.hpp>
#include <boost/asio/async_result.hpp>
#include <boost/asio/buffer.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/beast/core/error.hpp>
#include <boost/beast/core/role.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>

namespace canary::transport {

using TcpStream = boost::beast::tcp_stream;
using TlsStream = boost::beast::ssl_stream<boost::beast::tcp_stream>;

// A move-only completion handler with its type erased: Beast's composed
// operations are move-only, so std::function cannot hold them.
template <class... Args>
class ErasedHandler {
 public:
  ErasedHandler() = default;
  template <class Handler>
  explicit ErasedHandler(Handler&& handler)
      : impl_(std::make_unique<Impl<std::decay_t<Handler>>>(
            std::forward<Handler>(handler))) {}
  // Invokes and releases the handler (a handler runs at most once).
  void operator()(Args... args) {
    auto impl = std::move(impl_);
    impl->Call(std::forward<Args>(args)...);
  }

 private:
  struct Base {
    virtual ~Base() = default;
    virtual void Call(Args... args) = 0;
  };
  template <class Handler>
  struct Impl final : Base {
    explicit Impl(Handler&& h) : handler(std::move(h)) {}
    void Call(Args... args) override {
      std::move(handler)(std::forward<Args>(args)...);
    }
    Handler handler;
  };
  std::unique_ptr<Base> impl_;
};

using IoHandler = ErasedHandler<boost::beast::error_code, std::size_t>;
using DoneHandler = ErasedHandler<boost::beast::error_code>;

// Up to this many buffers go into one write (write_some may write less than
// it is given; a WebSocket frame or an HTTP response is a few buffers).
inline constexpr std::size_t kMaxWriteBuffers = 16;

// A ConstBufferSequence of at most kMaxWriteBuffers buffers.
struct WriteBuffers {
  std::array<boost::asio::const_buffer, kMaxWriteBuffers> buffers;
  std::size_t count = 0;
  const boost::asio::const_buffer* begin() const { return buffers.data(); }
  const boost::asio::const_buffer* end() const {
    return buffers.data() + count;
  }
};

class ByteStream {
 public:
  using executor_type = boost::asio::any_io_executor;

  // A plain TCP connection.
  explicit ByteStream(TcpStream&& tcp);
  explicit ByteStream(boost::asio::ip::tcp::socket&& socket);
  // A TLS connection over 'socket' (the handshake is the caller's: tls()).
  ByteStream(boost::asio::ip::tcp::socket&& socket,
             boost::asio::ssl::context& context);
  // A TLS stream built by the caller (client side: SNI, verification).
  explicit ByteStream(TlsStream&& tls);
  ByteStream(ByteStream&&) noexcept;
  ByteStream& operator=(ByteStream&&) noexcept;
  ~ByteStream();

  executor_type get_executor() noexcept;

  // The TCP layer, under TLS if any: deadlines (expires_after, which Beast
  // shares between the pending read and write), the socket. Never read or
  // write it directly on a TLS stream. Named as Beast's layers are, so that
  // beast::get_lowest_layer(websocket_stream) reaches it.
  TcpStream& next_layer() noexcept;
  // Null for a plain stream.
  TlsStream* tls() noexcept;
  bool is_tls() const noexcept { return tls_ != nullptr; }

  // "ADDRESS:PORT" of the peer, or "?".
  std::string Remote();
  // The peer's address alone (for per-address limits), or "".
  std::string RemoteAddress();

  template <class MutableBufferSequence, class ReadHandler>
  auto async_read_some(const MutableBufferSequence& buffers,
                       ReadHandler&& handler) {
    return boost::asio::async_initiate<
        ReadHandler, void(boost::beast::error_code, std::size_t)>(
        [this](auto&& h, const MutableBufferSequence& b) {
          auto ex = boost::asio::get_associated_executor(h, get_executor());
          StartRead(FirstBuffer(b), executor_type(std::move(ex)),
                    IoHandler(std::move(h)));
        },
        handler, buffers);
  }

  template <class ConstBufferSequence, class WriteHandler>
  auto async_write_some(const ConstBufferSequence& buffers,
                        WriteHandler&& handler) {
    return boost::asio::async_initiate<
        WriteHandler, void(boost::beast::error_code, std::size_t)>(
        [this](auto&& h, const ConstBufferSequence& b) {
          auto ex = boost::asio::get_associated_executor(h, get_executor());
          StartWrite(Gather(b), executor_type(std::move(ex)),
                     IoHandler(std::move(h)));
        },
        handler, buffers);
  }

  // For Beast's websocket close (see async_teardown below).
  void StartTeardown(boost::beast::role_type role, executor_type ex,
                     DoneHandler handler);
  void Teardown(boost::beast::role_type role, boost::beast::error_code& ec);

 private:
  // The peer's endpoint, or nullopt once the socket has no peer.
  std::optional<boost::asio::ip::tcp::endpoint> RemoteEndpoint();
  template <class MutableBufferSequence>
  static boost::asio::mutable_buffer FirstBuffer(
      const MutableBufferSequence& buffers) {
    for (auto it = boost::asio::buffer_sequence_begin(buffers);
         it != boost::asio::buffer_sequence_end(buffers); ++it) {
      boost::asio::mutable_buffer b(*it);
      if (b.size() > 0) return b;
    }
    return {};
  }
  template <class ConstBufferSequence>
  static WriteBuffers Gather(const ConstBufferSequence& buffers) {
    WriteBuffers out;
    for (auto it = boost::asio::buffer_sequence_begin(buffers);
         it != boost::asio::buffer_sequence_end(buffers) &&
         out.count < kMaxWriteBuffers;
         ++it) {
      boost::asio::const_buffer b(*it);
      if (b.size() > 0) out.buffers[out.count++] = b;
    }
    return out;
  }
  void StartRead(boost::asio::mutable_buffer buffer, executor_type ex,
                 IoHandler handler);
  void StartWrite(const WriteBuffers& buffers, executor_type ex,
                  IoHandler handler);

  // Exactly one is set; heap-held so that a move never relocates a stream an
  // operation may still refer to.
  std::unique_ptr<TcpStream> tcp_;
  std::unique_ptr<TlsStream> tls_;
};

// Found by argument-dependent lookup from Beast's websocket::stream, which
// tears its next layer down when the connection closes.
void teardown(boost::beast::role_type role, ByteStream& stream,
              boost::beast::error_code& ec);
template <class TeardownHandler>
void async_teardown(boost::beast::role_type role, ByteStream& stream,
                    TeardownHandler&& handler) {
  auto ex =
      boost::asio::get_associated_executor(handler, stream.get_executor());
  stream.StartTeardown(role, ByteStream::executor_type(std::move(ex)),
                       DoneHandler(std::forward<TeardownHandler>(handler)));
}

}  // namespace canary::transport

#endif  // CANARY_ROBOT_LINK_TRANSPORT_BYTE_STREAM_H_
