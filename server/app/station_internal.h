// What the station's files share: its limits and small helpers. Internal
// to server/app (the files of class Station); not an interface.
#ifndef CANARY_SERVER_APP_STATION_INTERNAL_H_
#define CANARY_SERVER_APP_STATION_INTERNAL_H_

#include <algorithm>
#include <array>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/string.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "robot-link/protocol/messages.h"
#include "server/net/http_message.h"
#include "server/net/stream.h"

namespace canary::server::station_internal {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using Json = nlohmann::json;
using robot_link::RobotKind;

// Scans queued for the pipeline beyond which older ones are shed (~20 ms of
// mapping work at 300 us a scan).
constexpr int kMaxQueuedScans = 64;

// Beast 1.74 has its own string_view.
inline std::string_view Sv(beast::string_view s) {
  return {s.data(), s.size()};
}

// Whether the request's Origin is this station (as the browser reached it),
// with only the scheme this station serves: on a TLS port an http:// origin
// is somebody else's.
// Answers an upgrade request with 'response' instead, then closes.
inline void RefuseUpgrade(AnyStream&& any, HttpResponse response) {
  SetSecurityHeaders(response);
  auto res = std::make_shared<HttpResponse>(std::move(response));
  auto stream = std::make_shared<AnyStream>(std::move(any));
  stream->next_layer().expires_after(std::chrono::seconds(10));
  http::async_write(*stream, *res,
                    [stream, res](beast::error_code, std::size_t) {
                      beast::error_code ec;
                      stream->next_layer().socket().shutdown(
                          net::ip::tcp::socket::shutdown_send, ec);
                    });
}

}  // namespace canary::server::station_internal

#endif  // CANARY_SERVER_APP_STATION_INTERNAL_H_
