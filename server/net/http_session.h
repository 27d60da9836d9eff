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

namespace canary::server {

using HttpRequest =
    boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse =
    boost::beast::http::response<boost::beast::http::string_body>;

class HttpApplication {
 public:
  virtual ~HttpApplication() = default;
  // For targets under /api/. Called on the session's strand; 'respond' must be
  // called exactly once, from any thread.
  virtual void HandleApi(const HttpRequest& request,
                         std::function<void(HttpResponse)> respond) = 0;
  // For WebSocket upgrades. Takes the socket (or drops it to refuse).
  virtual void HandleUpgrade(boost::asio::ip::tcp::socket&& socket,
                             HttpRequest request) = 0;
};

struct HttpLimits {
  std::size_t max_header_bytes = 8 * 1024;
  std::size_t max_body_bytes = 64 * 1024;
  int read_timeout_s = 30;
};

struct HttpContext {
  std::string web_root;  // Directory with the dashboard's files.
  std::shared_ptr<HttpApplication> app;
  HttpLimits limits;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(boost::asio::ip::tcp::socket&& socket,
              std::shared_ptr<const HttpContext> context);
  void Run();

 private:
  void DoRead();
  void OnRead(boost::beast::error_code ec, std::size_t bytes);
  void Respond(HttpResponse response);
  template <class Body>
  void Write(std::shared_ptr<boost::beast::http::response<Body>> response);
  void ServeFile(const HttpRequest& request);
  void OnWrite(bool close, boost::beast::error_code ec, std::size_t bytes);
  void DoClose();

  boost::beast::tcp_stream stream_;
  boost::beast::flat_buffer buffer_;
  std::shared_ptr<const HttpContext> context_;
  std::optional<
      boost::beast::http::request_parser<boost::beast::http::string_body>>
      parser_;
  std::shared_ptr<void>
      response_holder_;  // Keeps the response alive during the write.
  unsigned request_version_ = 11;
  bool request_keep_alive_ = true;
};

// Builds a JSON response ("application/json; charset=utf-8", no caching).
HttpResponse JsonResponse(boost::beast::http::status status, std::string body,
                          unsigned version, bool keep_alive);
// {"error": code, "message": message} with the given status.
HttpResponse ErrorResponse(boost::beast::http::status status,
                           const std::string& code, const std::string& message,
                           unsigned version, bool keep_alive);

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_HTTP_SESSION_H_
