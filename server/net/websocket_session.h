// One WebSocket connection (robot link or dashboard feed). Follows Beast's
// chat-multi example: the session owns its stream, runs on its own strand and
// keeps one write in flight. Unlike the example its queue is bounded: when a
// slow client falls behind, the oldest droppable frames go first and frames
// marked must-deliver (alarms) are kept.
#ifndef CANARY_SERVER_NET_WEBSOCKET_SESSION_H_
#define CANARY_SERVER_NET_WEBSOCKET_SESSION_H_

#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "server/net/stream.h"

namespace canary::server {

enum class ChannelKind { kRobot, kLive };

class WebSocketSession;

// Receives session events on the session's strand (a network thread).
// Implementations must not block. Each OnText/OnBinary must be answered by
// exactly one MessageDone() on the session, from any thread, once the message
// is processed: that is the backpressure that keeps a fast sender from
// queueing unbounded work behind the pipeline.
class WebSocketHandler {
 public:
  virtual ~WebSocketHandler() = default;
  virtual void OnOpen(const std::shared_ptr<WebSocketSession>& session) = 0;
  virtual void OnText(const std::shared_ptr<WebSocketSession>& session,
                      std::string text) = 0;
  virtual void OnBinary(const std::shared_ptr<WebSocketSession>& session,
                        std::string bytes) = 0;
  virtual void OnClosed(uint64_t session_id, ChannelKind kind) = 0;
};

struct WebSocketLimits {
  std::size_t max_message_bytes =
      1 << 20;  // Larger frames close the connection (1009).
  std::size_t max_queued_frames = 512;
  std::size_t max_queued_bytes = 16 << 20;
  // A link with no traffic for this long is closed; the station pings half
  // way through, so only a dead peer (robot out of radio range, no FIN) hits
  // it.
  int idle_timeout_s = 20;
  // Messages read but not yet processed; reading pauses at this many.
  int max_messages_in_flight = 32;
};

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(AnyStream&& stream, ChannelKind kind,
                   std::shared_ptr<WebSocketHandler> handler,
                   WebSocketLimits limits);
  ~WebSocketSession();

  // Completes the upgrade 'request' already read by the HTTP session.
  void Run(
      boost::beast::http::request<boost::beast::http::string_body> request);

  // Thread-safe. Queues a text frame. 'must_deliver' frames are never dropped
  // for a slow client; if they alone overflow the queue the client is closed.
  // 'urgent' frames (gas readings, alarms, commands) go ahead of the queued
  // frames that are neither urgent nor must-deliver (robot states, tiles,
  // stats), behind the others, so that a backlog of state does not delay a
  // reading; they are dropped only once no such state frame is left to
  // drop.
  void Send(std::shared_ptr<const std::string> frame, bool must_deliver = false,
            bool urgent = false);
  // Thread-safe. Drops queued droppable frames and sends a close frame after
  // the must-deliver ones.
  void Close(boost::beast::websocket::close_code code, std::string reason);
  // Thread-safe. See WebSocketHandler.
  void MessageDone();
  // Thread-safe. Raises the message size and in-flight limits (a robot link
  // gets its full limits only once it has authenticated).
  void Grant(std::size_t max_message_bytes, int max_messages_in_flight);
  // True once droppable frames were dropped since the last call: the client's
  // picture has holes and should be sent the full state again.
  bool TakeResyncNeeded() { return resync_needed_.exchange(false); }

  // Set before Run(): who opened it (for a dashboard, its login session),
  // so the handler can close it when that session ends. Read-only after.
  void set_principal(std::string principal) {
    principal_ = std::move(principal);
  }
  const std::string& principal() const { return principal_; }

  uint64_t id() const { return id_; }
  ChannelKind kind() const { return kind_; }
  const std::string& remote() const { return remote_; }
  uint64_t dropped_frames() const { return dropped_frames_; }
  // Thread-safe. From now on every frame this session drops is also added
  // to 'total', and so are those it dropped before: a count that outlives
  // the session (the live feed's, over every dashboard that ever joined).
  void CountDropsIn(std::shared_ptr<std::atomic<uint64_t>> total);

 private:
  struct Frame {
    std::shared_ptr<const std::string> data;
    bool must_deliver;
    bool urgent = false;
  };
  void OnAccept(boost::beast::error_code ec);
  void DoRead();
  void OnRead(boost::beast::error_code ec, std::size_t bytes);
  void Enqueue(Frame frame);
  void DoWrite();
  void OnWrite(boost::beast::error_code ec, std::size_t bytes);
  void DoClose();
  void OnClose(boost::beast::error_code ec);

  boost::asio::any_io_executor executor();

  std::string remote_;  // Before ws_: read from the stream ws_ takes.
  boost::beast::websocket::stream<AnyStream> ws_;
  boost::beast::flat_buffer buffer_;
  ChannelKind kind_;
  std::shared_ptr<WebSocketHandler> handler_;
  WebSocketLimits limits_;
  uint64_t id_;
  std::string principal_;
  std::deque<Frame> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool open_ = false;
  bool close_requested_ = false;
  bool closed_notified_ = false;
  boost::beast::websocket::close_reason close_reason_;
  std::atomic<uint64_t> dropped_frames_{0};
  std::shared_ptr<std::atomic<uint64_t>> drop_total_;  // The strand's.
  std::atomic<bool> resync_needed_{false};
  int messages_in_flight_ = 0;
  bool read_paused_ = false;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_WEBSOCKET_SESSION_H_
