// A WebSocketSession and a Beast client connected to it over loopback, in
// the test's own process: the session's real code on a real socket, with
// no station around it. The session runs on a strand of an io_context on
// its own thread, as in the station; the client is driven from the test's
// thread, each read bounded by a timeout so that a broken session fails a
// test instead of hanging it.
#ifndef CANARY_SERVER_NET_TESTING_WEBSOCKET_PAIR_H_
#define CANARY_SERVER_NET_TESTING_WEBSOCKET_PAIR_H_

#include <boost/asio/io_context.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "server/net/websocket_session.h"

namespace canary::server::testing {

// Records what a session tells its handler; thread-safe. Answers every
// message with MessageDone() unless told not to (to test the backpressure).
class RecordingHandler : public WebSocketHandler {
 public:
  explicit RecordingHandler(bool answer_messages = true)
      : answer_messages_(answer_messages) {}

  void OnOpen(const std::shared_ptr<WebSocketSession>& session) override;
  void OnText(const std::shared_ptr<WebSocketSession>& session,
              std::string text) override;
  void OnBinary(const std::shared_ptr<WebSocketSession>& session,
                std::string bytes) override;
  void OnClosed(uint64_t session_id, ChannelKind kind) override;

  // Waits up to 'timeout' for at least 'n' messages (text or binary).
  bool WaitForMessages(std::size_t n, std::chrono::milliseconds timeout);
  bool WaitForClosed(std::chrono::milliseconds timeout);
  std::vector<std::string> messages() const;
  int opened() const;
  int closed() const;

 private:
  void Record(const std::shared_ptr<WebSocketSession>& session,
              std::string message);

  const bool answer_messages_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::string> messages_;
  int opened_ = 0;
  int closed_ = 0;
};

// Polls 'done' every 5 ms for up to 'timeout'; whether it became true.
template <class F>
bool Eventually(F done,
                std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

struct ClientRead {
  boost::beast::error_code error;  // timed_out when nothing came in time.
  std::string message;
};

class WebSocketPair {
 public:
  // Opens a session of 'kind' with 'handler' and 'limits' (the upgrade
  // request's target is 'target') and connects the client to it from
  // 'client_address' (any of 127.0.0.0/8, to test per-address limits);
  // returns once the session is open (the handler's OnOpen has run).
  WebSocketPair(ChannelKind kind, std::shared_ptr<WebSocketHandler> handler,
                WebSocketLimits limits, const std::string& target = "/live",
                const std::string& client_address = "127.0.0.1");
  ~WebSocketPair();
  WebSocketPair(const WebSocketPair&) = delete;
  WebSocketPair& operator=(const WebSocketPair&) = delete;

  const std::shared_ptr<WebSocketSession>& session() const { return session_; }
  // Drops this pair's reference: the session lives as long as its own
  // operations (what a station's weak references see when a link ends).
  void ReleaseSession() { session_.reset(); }

  // The client's side.
  void Write(const std::string& text);
  // The next message, or the error that ended the wait (timed_out: none
  // came in time; the stream stays usable, and the next Read takes the
  // message that comes).
  ClientRead Read(std::chrono::milliseconds timeout);
  // The close frame's reason, once a Read returned websocket::error::closed.
  boost::beast::websocket::close_reason close_reason() const {
    return client_.reason();
  }
  // Ends the client's TCP connection without a close handshake.
  void DropClient();

 private:
  boost::asio::io_context server_io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type>
      server_work_;
  std::thread server_thread_;
  boost::asio::io_context client_io_;
  boost::beast::websocket::stream<boost::beast::tcp_stream> client_;
  std::shared_ptr<WebSocketSession> session_;
  // The client's read in progress (Read).
  boost::beast::flat_buffer read_buffer_;
  std::optional<boost::beast::error_code> read_done_;
  bool read_pending_ = false;
};

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_NET_TESTING_WEBSOCKET_PAIR_H_
