#include "server/net/testing/websocket_pair.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core/buffers_to_string.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>
#include <optional>
#include <utility>

namespace canary::server::testing {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

namespace {

// Forwards everything to the test's handler and says when the session is
// open: the client's handshake can complete before the session's own
// accept handler has run, and a Close() posted before that is lost (a
// station only closes a link after it has read from it, so after it).
class OpenSignal final : public WebSocketHandler {
 public:
  explicit OpenSignal(std::shared_ptr<WebSocketHandler> inner)
      : inner_(std::move(inner)) {}
  void OnOpen(const std::shared_ptr<WebSocketSession>& session) override {
    inner_->OnOpen(session);
    std::lock_guard lock(mutex_);
    open_ = true;
    changed_.notify_all();
  }
  void OnText(const std::shared_ptr<WebSocketSession>& session,
              std::string text) override {
    inner_->OnText(session, std::move(text));
  }
  void OnBinary(const std::shared_ptr<WebSocketSession>& session,
                std::string bytes) override {
    inner_->OnBinary(session, std::move(bytes));
  }
  void OnClosed(uint64_t session_id, ChannelKind kind) override {
    inner_->OnClosed(session_id, kind);
  }
  void WaitOpen(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, timeout, [&] { return open_; });
  }

 private:
  const std::shared_ptr<WebSocketHandler> inner_;
  std::mutex mutex_;
  std::condition_variable changed_;
  bool open_ = false;
};

}  // namespace

void RecordingHandler::OnOpen(const std::shared_ptr<WebSocketSession>&) {
  std::lock_guard lock(mutex_);
  ++opened_;
  changed_.notify_all();
}

void RecordingHandler::Record(const std::shared_ptr<WebSocketSession>& session,
                              std::string message) {
  {
    std::lock_guard lock(mutex_);
    messages_.push_back(std::move(message));
    changed_.notify_all();
  }
  if (answer_messages_) session->MessageDone();
}

void RecordingHandler::OnText(const std::shared_ptr<WebSocketSession>& session,
                              std::string text) {
  Record(session, std::move(text));
}

void RecordingHandler::OnBinary(
    const std::shared_ptr<WebSocketSession>& session, std::string bytes) {
  Record(session, std::move(bytes));
}

void RecordingHandler::OnClosed(uint64_t, ChannelKind) {
  std::lock_guard lock(mutex_);
  ++closed_;
  changed_.notify_all();
}

bool RecordingHandler::WaitForMessages(std::size_t n,
                                       std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return changed_.wait_for(lock, timeout,
                           [&] { return messages_.size() >= n; });
}

bool RecordingHandler::WaitForClosed(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return changed_.wait_for(lock, timeout, [&] { return closed_ > 0; });
}

std::vector<std::string> RecordingHandler::messages() const {
  std::lock_guard lock(mutex_);
  return messages_;
}

int RecordingHandler::opened() const {
  std::lock_guard lock(mutex_);
  return opened_;
}

int RecordingHandler::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

WebSocketPair::WebSocketPair(ChannelKind kind,
                             std::shared_ptr<WebSocketHandler> handler,
                             WebSocketLimits limits, const std::string& target,
                             const std::string& client_address)
    : server_work_(net::make_work_guard(server_io_)),
      server_thread_([this] { server_io_.run(); }),
      client_(client_io_) {
  tcp::acceptor acceptor(server_io_, {net::ip::address_v4::loopback(), 0});
  auto signal = std::make_shared<OpenSignal>(std::move(handler));
  // The HTTP session's part: accept, read the upgrade request, hand the
  // socket to a WebSocketSession on its own strand.
  std::thread accept([&] {
    tcp::socket socket(net::make_strand(server_io_));
    acceptor.accept(socket);
    beast::flat_buffer buffer;
    http::request<http::string_body> request;
    http::read(socket, buffer, request);
    session_ = std::make_shared<WebSocketSession>(AnyStream(std::move(socket)),
                                                  kind, signal, limits);
    session_->Run(std::move(request));
  });
  tcp::socket& client_socket = beast::get_lowest_layer(client_).socket();
  client_socket.open(tcp::v4());
  client_socket.bind({net::ip::make_address(client_address), 0});
  client_socket.connect(acceptor.local_endpoint());
  client_.handshake("127.0.0.1", target);
  accept.join();
  signal->WaitOpen(std::chrono::seconds(10));
}

WebSocketPair::~WebSocketPair() {
  beast::error_code ignored;
  beast::get_lowest_layer(client_).socket().close(ignored);
  server_work_.reset();
  server_io_.stop();
  server_thread_.join();
}

void WebSocketPair::Write(const std::string& text) {
  client_.text(true);
  client_.write(net::buffer(text));
}

ClientRead WebSocketPair::Read(std::chrono::milliseconds timeout) {
  // A read that timed out stays pending and the next Read waits on it:
  // cancelling a WebSocket read would leave the stream unusable.
  if (!read_pending_) {
    read_buffer_.clear();
    read_done_.reset();
    read_pending_ = true;
    client_.async_read(read_buffer_, [this](beast::error_code ec, std::size_t) {
      read_done_ = ec;
    });
  }
  client_io_.restart();
  client_io_.run_for(timeout);
  if (!read_done_) return {net::error::timed_out, ""};
  read_pending_ = false;
  return {*read_done_, beast::buffers_to_string(read_buffer_.data())};
}

void WebSocketPair::DropClient() {
  beast::error_code ignored;
  beast::get_lowest_layer(client_).socket().close(ignored);
}

}  // namespace canary::server::testing
