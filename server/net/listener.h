// Accepts TCP connections on one endpoint and starts an HttpSession for each.
#ifndef CANARY_SERVER_NET_LISTENER_H_
#define CANARY_SERVER_NET_LISTENER_H_

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <chrono>
#include <memory>
#include <string>

#include "common/result.h"
#include "server/net/http_session.h"

namespace canary::server {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // Opens, binds and listens; fails with a clear message (e.g. port in use).
  static Result<std::shared_ptr<Listener>> Create(
      boost::asio::io_context& ioc,
      const boost::asio::ip::tcp::endpoint& endpoint,
      std::shared_ptr<const HttpContext> context);
  void Run();
  // Thread-safe: stops accepting new connections.
  void Stop();
  // The bound port (useful with port 0).
  unsigned short port() const { return port_; }

 private:
  Listener(boost::asio::io_context& ioc,
           std::shared_ptr<const HttpContext> context);
  void DoAccept();
  void OnAccept(boost::beast::error_code ec,
                boost::asio::ip::tcp::socket socket);
  void Refuse(boost::asio::ip::tcp::socket socket, const std::string& address);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer retry_timer_;
  std::shared_ptr<const HttpContext> context_;
  unsigned short port_ = 0;
  std::chrono::steady_clock::time_point last_refusal_log_{};
};

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_LISTENER_H_
