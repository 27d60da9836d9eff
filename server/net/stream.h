// The two kinds of connection the station serves on its one port: plain TCP
// (loopback, or when the operator allows it) and TLS (OpenSSL through
// Beast's ssl_stream). Sessions hold either and visit it for each operation.
#ifndef CANARY_SERVER_NET_STREAM_H_
#define CANARY_SERVER_NET_STREAM_H_

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl/ssl_stream.hpp>
#include <string>
#include <variant>

namespace canary::server {

using PlainStream = boost::beast::tcp_stream;
using TlsStream = boost::beast::ssl_stream<boost::beast::tcp_stream>;
using AnyStream = std::variant<PlainStream, TlsStream>;

// "ADDRESS:PORT" of the peer, or "?".
inline std::string RemoteOf(AnyStream& stream) {
  return std::visit(
      [](auto& s) -> std::string {
        boost::beast::error_code ec;
        const auto ep =
            boost::beast::get_lowest_layer(s).socket().remote_endpoint(ec);
        return ec ? "?"
                  : ep.address().to_string() + ":" + std::to_string(ep.port());
      },
      stream);
}

// The peer's address alone (for per-address limits), or "".
inline std::string RemoteAddressOf(AnyStream& stream) {
  return std::visit(
      [](auto& s) -> std::string {
        boost::beast::error_code ec;
        const auto ep =
            boost::beast::get_lowest_layer(s).socket().remote_endpoint(ec);
        return ec ? "" : ep.address().to_string();
      },
      stream);
}

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_STREAM_H_
