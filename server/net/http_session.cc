#include "server/net/http_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>

#include "common/logging.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;

namespace {

constexpr int kWriteTimeoutS = 60;

constexpr std::size_t kReadHeaderBytes = 4096;
constexpr std::size_t kReadBodyBytes = 65536;

AnyStream MakeStream(net::ip::tcp::socket&& socket,
                     const std::shared_ptr<net::ssl::context>& tls) {
  return tls ? AnyStream(std::move(socket), *tls)
             : AnyStream(std::move(socket));
}

constexpr int kHandshakeTimeoutS = 10;

}  // namespace

HttpSession::HttpSession(net::ip::tcp::socket&& socket,
                         std::shared_ptr<const HttpContext> context,
                         ConnectionLimit::Slot slot)
    : stream_(MakeStream(std::move(socket), context->tls)),
      context_(std::move(context)),
      slot_(std::move(slot)) {
  remote_ = stream_.RemoteAddress();
}

transport::TcpStream& HttpSession::lowest() { return stream_.next_layer(); }

void HttpSession::Run() {
  net::dispatch(lowest().get_executor(), [self = shared_from_this()] {
    auto* tls = self->stream_.tls();
    if (tls == nullptr) return self->DoRead();
    self->lowest().expires_after(std::chrono::seconds(kHandshakeTimeoutS));
    tls->async_handshake(
        net::ssl::stream_base::server,
        beast::bind_front_handler(&HttpSession::OnHandshake, self));
  });
}

void HttpSession::OnHandshake(beast::error_code ec) {
  if (ec) {
    // Plain HTTP to a TLS port, a scanner, an old client: nothing to answer.
    context_->counters->tls_handshakes_failed++;
    CANARY_LOG(Debug) << "TLS handshake from " << remote_
                      << " failed: " << ec.message();
    return;
  }
  DoRead();
}

void HttpSession::DoRead() {
  parser_.emplace();
  parser_->header_limit(
      static_cast<std::uint32_t>(context_->limits.max_header_bytes));
  parser_->body_limit(context_->limits.max_body_bytes);
  header_bytes_ = 0;
  // One deadline for the whole request, header and body: a trickle of bytes
  // does not renew it.
  lowest().expires_after(std::chrono::seconds(context_->limits.read_timeout_s));
  ContinueRequest();
}

void HttpSession::ContinueRequest() {
  const beast::error_code ec = ParseRequestBounded(
      *parser_, buffer_, context_->limits.max_header_bytes, header_bytes_);
  if (ec == http::error::need_more) {
    // The body (bounded by body_limit) comes in larger reads than the header.
    const std::size_t bytes =
        parser_->is_header_done() ? kReadBodyBytes : kReadHeaderBytes;
    stream_.async_read_some(buffer_.prepare(bytes),
                            beast::bind_front_handler(&HttpSession::OnReadSome,
                                                      shared_from_this()));
    return;
  }
  OnRead(ec, 0);
}

void HttpSession::OnReadSome(beast::error_code ec, std::size_t bytes) {
  buffer_.commit(bytes);
  if (ec == net::error::eof) {
    // Between requests that is a clean close; inside one, a cut-off request.
    const bool nothing = header_bytes_ + buffer_.size() == 0;
    return OnRead(
        nothing ? http::error::end_of_stream : http::error::partial_message, 0);
  }
  if (ec) return OnRead(ec, 0);
  ContinueRequest();
}

void HttpSession::OnRead(beast::error_code ec, std::size_t) {
  if (ec == http::error::end_of_stream || ec == net::error::operation_aborted)
    return DoClose();
  if (ec == beast::error::timeout) {  // tcp_stream closed the socket.
    context_->counters->read_timeouts++;
    return;
  }
  if (ec == net::ssl::error::stream_truncated) return;  // Peer vanished.
  if (ec) {
    // Over-long headers or bodies and garbage: answer once, then close.
    request_version_ = 11;
    request_keep_alive_ = false;
    context_->counters->requests_refused++;
    Respond(ReadErrorResponse(ec));
    return;
  }
  HttpRequest request = parser_->release();
  request_version_ = request.version();
  request_keep_alive_ = request.keep_alive();
  request_is_head_ = request.method() == http::verb::head;

  if (beast::websocket::is_upgrade(request)) {
    lowest().expires_never();
    slot_.reset();
    context_->app->HandleUpgrade(std::move(stream_), std::move(request));
    return;
  }
  const std::string_view target(request.target().data(),
                                request.target().size());
  if (target.substr(0, 5) == "/api/" || target == "/api") {
    auto self = shared_from_this();
    context_->app->HandleApi(request, remote_, [self](HttpResponse response) {
      net::post(self->lowest().get_executor(),
                [self, r = std::move(response)]() mutable {
                  self->Respond(std::move(r));
                });
    });
    return;
  }
  if (auto refusal = context_->app->CheckFileAccess(request))
    return Respond(std::move(*refusal));
  ServeFile(request);
}

void HttpSession::ServeFile(const HttpRequest& request) {
  if (request.method() != http::verb::get &&
      request.method() != http::verb::head) {
    return Respond(ErrorResponse(http::status::method_not_allowed,
                                 "method_not_allowed", "only GET and HEAD",
                                 request_version_, request_keep_alive_));
  }
  std::string target(request.target());
  if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
  if (!IsSafeTarget(target)) {
    return Respond(ErrorResponse(http::status::bad_request, "bad_path",
                                 "illegal request target", request_version_,
                                 request_keep_alive_));
  }
  if (target.back() == '/') target += "index.html";
  const std::string path = context_->web_root + target;
  beast::error_code ec;
  http::file_body::value_type body;
  // A directory opens too (and reads as nothing): only files are served.
  std::error_code fs_ec;
  const bool file = std::filesystem::is_regular_file(path, fs_ec);
  if (file) body.open(path.c_str(), beast::file_mode::scan, ec);
  if (!file || ec) {
    return Respond(ErrorResponse(http::status::not_found, "not_found",
                                 target + " not found", request_version_,
                                 request_keep_alive_));
  }
  const auto size = body.size();
  auto res = std::make_shared<http::response<http::file_body>>(
      std::piecewise_construct, std::make_tuple(std::move(body)),
      std::make_tuple(http::status::ok, request_version_));
  res->set(http::field::server, "canary-station");
  res->set(http::field::content_type, MimeType(path));
  // The dashboard changes with the station; never serve a stale module.
  res->set(http::field::cache_control, "no-cache");
  res->content_length(size);
  res->keep_alive(request_keep_alive_);
  if (request.method() == http::verb::head) {
    HttpResponse head{http::status::ok, request_version_};
    head.set(http::field::content_type, MimeType(path));
    head.content_length(size);
    head.keep_alive(request_keep_alive_);
    return Respond(std::move(head));
  }
  Write(std::move(res));
}

void HttpSession::Respond(HttpResponse response) {
  const beast::string_view spool_field(kSpoolFileField.data(),
                                       kSpoolFileField.size());
  if (auto spool = response.find(spool_field); spool != response.end()) {
    const std::string path(spool->value());
    response.erase(spool_field);
    return RespondWithFile(std::move(response), path);
  }
  if (request_is_head_ && !response.body().empty()) {
    // An answer to HEAD has the headers of the answer to GET and no body
    // (RFC 9110 9.3.2), errors included, or the next response is garbled.
    const auto length = response.body().size();
    response.body().clear();
    response.content_length(length);
  }
  Write(std::make_shared<HttpResponse>(std::move(response)));
}

void HttpSession::RespondWithFile(HttpResponse head, const std::string& path) {
  beast::error_code ec;
  http::file_body::value_type body;
  body.open(path.c_str(), beast::file_mode::scan, ec);
  // The name goes now: the open file stays readable, and nothing is left
  // behind however the connection ends.
  std::error_code remove_ec;
  std::filesystem::remove(path, remove_ec);
  if (ec) {
    return Respond(ErrorResponse(http::status::internal_server_error,
                                 "export_failed", "the export file is gone",
                                 request_version_, request_keep_alive_));
  }
  const auto size = body.size();
  if (request_is_head_) {
    head.content_length(size);
    return Respond(std::move(head));
  }
  auto res = std::make_shared<http::response<http::file_body>>(
      std::piecewise_construct, std::make_tuple(std::move(body)),
      std::make_tuple(head.result(), head.version()));
  for (const auto& field : head) res->set(field.name_string(), field.value());
  res->content_length(size);
  res->keep_alive(head.keep_alive());
  Write(std::move(res));
}

template <class Body>
void HttpSession::Write(std::shared_ptr<http::response<Body>> res) {
  SetSecurityHeaders(*res, stream_.tls() != nullptr);
  response_holder_ = res;
  // A fresh deadline for the write: the read's may be spent (Beast shares it).
  lowest().expires_after(std::chrono::seconds(kWriteTimeoutS));
  http::async_write(
      stream_, *res,
      beast::bind_front_handler(&HttpSession::OnWrite, shared_from_this(),
                                res->need_eof()));
}

void HttpSession::OnWrite(bool close, beast::error_code ec, std::size_t) {
  response_holder_.reset();
  if (ec) return;
  if (close) return DoClose();
  DoRead();
}

void HttpSession::DoClose() {
  if (auto* tls = stream_.tls()) {
    lowest().expires_after(std::chrono::seconds(kHandshakeTimeoutS));
    tls->async_shutdown(beast::bind_front_handler(&HttpSession::OnShutdown,
                                                  shared_from_this()));
    return;
  }
  beast::error_code ec;
  lowest().socket().shutdown(net::ip::tcp::socket::shutdown_send, ec);
}

void HttpSession::OnShutdown(beast::error_code) {
  beast::error_code ec;
  lowest().socket().close(ec);
}

}  // namespace canary::server
