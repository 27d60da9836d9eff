// One HTTP connection: reads requests with size limits and timeouts, serves
// static files itself, hands /api/ requests to the application, and moves the
// socket to a WebSocketSession on an upgrade (one port for everything).
#ifndef CANARY_SERVER_NET_HTTP_SESSION_H_
#define CANARY_SERVER_NET_HTTP_SESSION_H_

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "server/net/connection_limit.h"
#include "server/net/http_message.h"
#include "server/net/stream.h"

namespace canary::server {

class HttpApplication {
 public:
  virtual ~HttpApplication() = default;
  // For targets under /api/. Called on the session's strand; 'respond' must be
  // called exactly once, from any thread. 'remote' is the peer's address.
  virtual void HandleApi(const HttpRequest& request, const std::string& remote,
                         std::function<void(HttpResponse)> respond) = 0;
  // For every other target before the file is served: a response instead
  // (a redirect to the login page, 401), or nullopt to serve it. Called on
  // the session's strand; must not block.
  virtual std::optional<HttpResponse> CheckFileAccess(
      const HttpRequest& request) = 0;
  // For WebSocket upgrades. Takes the stream (or drops it to refuse).
  virtual void HandleUpgrade(AnyStream&& stream, HttpRequest request) = 0;
};

struct HttpContext {
  std::string web_root;  // Directory with the dashboard's files.
  std::shared_ptr<HttpApplication> app;
  HttpLimits limits;
  // Set: every connection is TLS (no plain HTTP on the same port).
  std::shared_ptr<boost::asio::ssl::context> tls;
  // Open HTTP connections per peer address (a WebSocket leaves it when it
  // upgrades; the application bounds those itself).
  std::shared_ptr<ConnectionLimit> connections =
      std::make_shared<ConnectionLimit>(128, 1024);
  std::shared_ptr<HttpCounters> counters = std::make_shared<HttpCounters>();
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  // 'slot' counts this connection against its address until it closes or
  // upgrades.
  HttpSession(boost::asio::ip::tcp::socket&& socket,
              std::shared_ptr<const HttpContext> context,
              ConnectionLimit::Slot slot);
  void Run();

 private:
  void OnHandshake(boost::beast::error_code ec);
  void DoRead();
  void ContinueRequest();
  void OnReadSome(boost::beast::error_code ec, std::size_t bytes);
  void OnRead(boost::beast::error_code ec, std::size_t bytes);
  void Respond(HttpResponse response);
  // 'head' with the file at 'path' as its body (see SpoolFileResponse).
  void RespondWithFile(HttpResponse head, const std::string& path);
  template <class Body>
  void Write(std::shared_ptr<boost::beast::http::response<Body>> response);
  void ServeFile(const HttpRequest& request);
  void OnWrite(bool close, boost::beast::error_code ec, std::size_t bytes);
  void DoClose();
  void OnShutdown(boost::beast::error_code ec);

  transport::TcpStream& lowest();  // The TCP layer under either kind.

  AnyStream stream_;
  boost::beast::flat_buffer buffer_;
  std::shared_ptr<const HttpContext> context_;
  ConnectionLimit::Slot slot_;
  std::optional<
      boost::beast::http::request_parser<boost::beast::http::string_body>>
      parser_;
  std::size_t header_bytes_ = 0;  // Of the request being read.
  std::string remote_;            // Peer address, for the application's logs.
  std::shared_ptr<void>
      response_holder_;  // Keeps the response alive during the write.
  unsigned request_version_ = 11;
  bool request_keep_alive_ = true;
  bool request_is_head_ = false;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_HTTP_SESSION_H_
