#include "server/net/websocket_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>

#include "common/logging.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;

namespace {
std::atomic<uint64_t> next_session_id{1};
}

WebSocketSession::WebSocketSession(AnyStream&& stream, ChannelKind kind,
                                   std::shared_ptr<WebSocketHandler> handler,
                                   WebSocketLimits limits)
    : remote_(stream.Remote()),
      ws_(std::move(stream)),
      kind_(kind),
      handler_(std::move(handler)),
      limits_(limits),
      id_(next_session_id++) {}

net::any_io_executor WebSocketSession::executor() { return ws_.get_executor(); }

WebSocketSession::~WebSocketSession() {
  if (open_ && !closed_notified_) handler_->OnClosed(id_, kind_);
}

void WebSocketSession::Run(http::request<http::string_body> request) {
  auto timeouts =
      websocket::stream_base::timeout::suggested(beast::role_type::server);
  timeouts.idle_timeout = std::chrono::seconds(limits_.idle_timeout_s);
  timeouts.keep_alive_pings = true;
  ws_.set_option(timeouts);
  ws_.set_option(
      websocket::stream_base::decorator([](websocket::response_type& res) {
        res.set(http::field::server, "canary-station");
      }));
  ws_.read_message_max(limits_.max_message_bytes);
  ws_.async_accept(request,
                   beast::bind_front_handler(&WebSocketSession::OnAccept,
                                             shared_from_this()));
}

void WebSocketSession::OnAccept(beast::error_code ec) {
  if (ec) {
    CANARY_LOG(Warning) << "websocket accept from " << remote_
                        << " failed: " << ec.message();
    return;
  }
  open_ = true;
  handler_->OnOpen(shared_from_this());
  DoRead();
}

void WebSocketSession::DoRead() {
  ws_.async_read(buffer_, beast::bind_front_handler(&WebSocketSession::OnRead,
                                                    shared_from_this()));
}

void WebSocketSession::OnRead(beast::error_code ec, std::size_t /*bytes*/) {
  if (ec) {
    if (ec == websocket::error::message_too_big) {
      CANARY_LOG(Warning) << "closing " << remote_ << ": message over "
                          << limits_.max_message_bytes << " bytes";
    } else if (ec != websocket::error::closed &&
               ec != net::error::operation_aborted && ec != net::error::eof &&
               ec != net::error::connection_reset) {
      CANARY_LOG(Info) << "websocket " << remote_
                       << " read ended: " << ec.message();
    }
    if (open_ && !closed_notified_) {
      closed_notified_ = true;
      handler_->OnClosed(id_, kind_);
    }
    return;
  }
  ++messages_in_flight_;
  if (ws_.got_text()) {
    handler_->OnText(shared_from_this(),
                     beast::buffers_to_string(buffer_.data()));
  } else {
    handler_->OnBinary(shared_from_this(),
                       beast::buffers_to_string(buffer_.data()));
  }
  buffer_.consume(buffer_.size());
  if (messages_in_flight_ >= limits_.max_messages_in_flight) {
    read_paused_ = true;  // MessageDone() resumes.
    return;
  }
  DoRead();
}

void WebSocketSession::MessageDone() {
  net::post(executor(), [self = shared_from_this()] {
    --self->messages_in_flight_;
    if (self->read_paused_ &&
        self->messages_in_flight_ < self->limits_.max_messages_in_flight) {
      self->read_paused_ = false;
      self->DoRead();
    }
  });
}

void WebSocketSession::Grant(std::size_t max_message_bytes,
                             int max_messages_in_flight) {
  net::post(executor(), [self = shared_from_this(), max_message_bytes,
                         max_messages_in_flight] {
    self->limits_.max_message_bytes = max_message_bytes;
    self->limits_.max_messages_in_flight = max_messages_in_flight;
    self->ws_.read_message_max(max_message_bytes);
    if (self->read_paused_ &&
        self->messages_in_flight_ < self->limits_.max_messages_in_flight) {
      self->read_paused_ = false;
      self->DoRead();
    }
  });
}

void WebSocketSession::Send(std::shared_ptr<const std::string> frame,
                            bool must_deliver, bool urgent) {
  net::post(executor(),
            [self = shared_from_this(),
             f = Frame{std::move(frame), must_deliver, urgent}]() mutable {
              self->Enqueue(std::move(f));
            });
}

void WebSocketSession::CountDropsIn(
    std::shared_ptr<std::atomic<uint64_t>> total) {
  // On the strand, where frames are dropped: none is counted twice or
  // missed between the two counts.
  net::post(executor(), [self = shared_from_this(), total = std::move(total)] {
    if (self->drop_total_ == total) return;
    self->drop_total_ = total;
    *total += self->dropped_frames_;
  });
}

void WebSocketSession::Enqueue(Frame frame) {
  if (!open_ || close_requested_) return;
  queued_bytes_ += frame.data->size();
  const auto first = queue_.begin() + (writing_ ? 1 : 0);  // Not on the wire.
  if (frame.urgent) {
    // Behind the last urgent or must-deliver frame (their order holds, and
    // nothing overtakes a snapshot queued before it), ahead of the rest.
    auto at = queue_.end();
    while (at != first && !(at - 1)->urgent && !(at - 1)->must_deliver) --at;
    queue_.insert(at, std::move(frame));
  } else {
    queue_.push_back(std::move(frame));
  }
  // Make room by dropping the oldest droppable frames, state before urgent
  // ones, never the one on the wire (the front while writing).
  const auto over = [&] {
    return queue_.size() > limits_.max_queued_frames ||
           queued_bytes_ > limits_.max_queued_bytes;
  };
  for (const bool urgent_too : {false, true}) {
    auto it = queue_.begin() + (writing_ ? 1 : 0);
    while (over() && it != queue_.end()) {
      if (!it->must_deliver && (urgent_too || !it->urgent)) {
        queued_bytes_ -= it->data->size();
        it = queue_.erase(it);
        // The flag before the counts: whoever sees a drop counted finds
        // the resync asked for.
        resync_needed_ = true;
        dropped_frames_++;
        if (drop_total_) ++*drop_total_;
      } else {
        ++it;
      }
    }
  }
  if (queue_.size() > limits_.max_queued_frames ||
      queued_bytes_ > limits_.max_queued_bytes) {
    CANARY_LOG(Warning) << "closing " << remote_
                        << ": client too slow for must-deliver frames";
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
    return;
  }
  if (!writing_) DoWrite();
}

void WebSocketSession::DoWrite() {
  if (queue_.empty()) {
    if (close_requested_) DoClose();
    return;
  }
  writing_ = true;
  ws_.text(true);
  ws_.async_write(net::buffer(*queue_.front().data),
                  beast::bind_front_handler(&WebSocketSession::OnWrite,
                                            shared_from_this()));
}

void WebSocketSession::OnWrite(beast::error_code ec, std::size_t) {
  writing_ = false;
  if (ec) {
    queue_.clear();
    queued_bytes_ = 0;
    return;  // The read side reports the end.
  }
  queued_bytes_ -= queue_.front().data->size();
  queue_.pop_front();
  DoWrite();
}

void WebSocketSession::Close(websocket::close_code code, std::string reason) {
  net::post(executor(), [self = shared_from_this(), code,
                         reason = std::move(reason)] {
    if (!self->open_ || self->close_requested_) return;
    self->close_requested_ = true;
    self->close_reason_ = websocket::close_reason(code, reason);
    // Say goodbye promptly: state frames can go, alarms cannot.
    auto& q = self->queue_;
    for (auto it = q.begin() + (self->writing_ ? 1 : 0); it != q.end();) {
      if (!it->must_deliver) {
        self->queued_bytes_ -= it->data->size();
        it = q.erase(it);
      } else {
        ++it;
      }
    }
    if (!self->writing_) self->DoClose();
  });
}

void WebSocketSession::DoClose() {
  ws_.async_close(close_reason_,
                  beast::bind_front_handler(&WebSocketSession::OnClose,
                                            shared_from_this()));
}

void WebSocketSession::OnClose(beast::error_code) {
  // The pending read completes with 'closed' and notifies the handler.
}

}  // namespace canary::server
