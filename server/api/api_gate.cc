#include "server/api/api_gate.h"

#include <boost/beast/http.hpp>

#include "common/logging.h"
#include "common/security/token.h"
#include "server/auth/roles.h"

namespace canary::server {

namespace beast = boost::beast;
namespace http = beast::http;

namespace {

// Beast 1.74 has its own string_view.
std::string_view Sv(beast::string_view s) { return {s.data(), s.size()}; }

// For the audit log: what a refused request tried.
std::string RequestLine(const HttpRequest& request) {
  return std::string(request.method_string()) + " " +
         std::string(PathOf(Sv(request.target()))).substr(0, 200);
}

}  // namespace

std::string_view PathOf(std::string_view target) {
  return target.substr(0, target.find('?'));
}

bool SameOrigin(const HttpRequest& request, bool tls) {
  const auto origin = request[http::field::origin];
  const std::string host(request[http::field::host]);
  return origin == (tls ? "https://" : "http://") + host;
}

bool IsAccountRoute(RouteId id) {
  switch (id) {
    case RouteId::kLogin:
    case RouteId::kLogout:
    case RouteId::kSession:
    case RouteId::kChangeOwnPassword:
    case RouteId::kUsers:
    case RouteId::kCreateUser:
    case RouteId::kChangeUser:
    case RouteId::kAudit:
      return true;
    default:
      return false;
  }
}

bool IsPublicFile(std::string_view path) {
  return path == "/login.html" || path == "/login.js" || path == "/style.css" ||
         path == "/theme.js" || path == "/favicon.ico";
}

std::variant<ApiCall, HttpResponse> AdmitApiRequest(const HttpRequest& request,
                                                    const std::string& remote,
                                                    AuthService& auth, bool tls,
                                                    Time now) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  ApiCall call;
  call.remote = remote;
  call.identity = auth.Authenticate(Sv(request[http::field::cookie]), now);
  const RouteMatch match =
      MatchRoute(request.method(), PathOf(Sv(request.target())));
  const bool is_public = match.route && match.route->access == Access::kPublic;
  if (!call.identity && !is_public) {
    // A dashboard whose account was changed or disabled learns that its
    // session ended, whichever comes first: this or the feed's close.
    if (auth.SessionEnded(Sv(request[http::field::cookie]))) {
      return ErrorResponse(
          http::status::unauthorized, "session_ended",
          "your session was ended by a change to your account; log in again", v,
          ka);
    }
    return ErrorResponse(http::status::unauthorized, "unauthenticated",
                         "log in first (POST /api/login)", v, ka);
  }
  if (!match.route) {
    return match.path_known
               ? ErrorResponse(
                     http::status::method_not_allowed, "method_not_allowed",
                     "not with " + std::string(request.method_string()), v, ka)
               : ErrorResponse(http::status::not_found, "not_found",
                               "no API endpoint " +
                                   std::string(PathOf(Sv(request.target()))),
                               v, ka);
  }
  call.route = match.route;
  call.params = match.params;
  if (call.identity && !Allows(call.identity->role, call.route->access)) {
    if (IsStateChanging(request.method())) {
      auth.Audit(call.actor(), "denied", RequestLine(request), "denied",
                 "role " + std::string(RoleName(call.identity->role)) +
                     ", needs " + std::string(AccessName(call.route->access)),
                 now);
    }
    return ErrorResponse(
        http::status::forbidden, "forbidden",
        "this needs the " + std::string(AccessName(call.route->access)) +
            " role; you are " + std::string(RoleName(call.identity->role)),
        v, ka);
  }
  if (IsStateChanging(request.method())) {
    // A page on another site must not act through the operator's browser:
    // SameSite=Strict keeps the cookie from cross-site requests, the origin
    // check and the per-session CSRF token stop the rest.
    if (!request[http::field::origin].empty() && !SameOrigin(request, tls)) {
      return ErrorResponse(http::status::forbidden, "cross_origin",
                           "cross-origin request refused", v, ka);
    }
    if (!is_public && !security::ConstantTimeEquals(
                          Sv(request[beast::string_view(kCsrfHeader.data(),
                                                        kCsrfHeader.size())]),
                          call.identity->csrf_token)) {
      return ErrorResponse(
          http::status::forbidden, "csrf",
          "missing or wrong " + std::string(kCsrfHeader) + " header", v, ka);
    }
  }
  return call;
}

std::variant<UpgradeAdmission, HttpResponse> AdmitUpgrade(
    const HttpRequest& request, AuthService& auth, bool tls, Time now) {
  const std::string_view target = PathOf(Sv(request.target()));
  UpgradeAdmission admitted;
  if (target == "/robot") {
    admitted.kind = ChannelKind::kRobot;
    // After the welcome, frames up to 4 MiB (binary sensor data) are read
    // and answered (WebSocketSession::Grant); the codec refuses text over
    // its own limit with an error frame. Larger frames close the link
    // (1009).
    admitted.limits.max_message_bytes = kPreHelloMaxMessageBytes;
    admitted.limits.max_messages_in_flight = kPreHelloMessagesInFlight;
    admitted.limits.max_queued_frames = 256;
    admitted.limits.max_queued_bytes = 1 << 20;
    admitted.limits.idle_timeout_s = 10;
  } else if (target == "/live") {
    admitted.kind = ChannelKind::kLive;
    admitted.limits.max_message_bytes = 4096;
    // The snapshot of a large site is must-deliver and must fit.
    admitted.limits.max_queued_bytes = 64 << 20;
  } else {
    return ErrorResponse(http::status::not_found, "not_found",
                         "no WebSocket at " + std::string(target),
                         request.version(), false);
  }
  // Browsers send Origin and let any page open a WebSocket anywhere, so a
  // page in the operator's browser could pose as a robot or read the feed.
  if (const auto origin = request[http::field::origin]; !origin.empty()) {
    if (admitted.kind == ChannelKind::kRobot || !SameOrigin(request, tls)) {
      const std::string refusal =
          "WebSocket from origin '" + std::string(origin) + "' refused";
      CANARY_LOG(Warning) << refusal;
      return ErrorResponse(http::status::forbidden, "forbidden", refusal,
                           request.version(), false);
    }
  }
  if (admitted.kind == ChannelKind::kLive) {
    admitted.viewer = auth.Authenticate(Sv(request[http::field::cookie]), now);
    if (!admitted.viewer) {
      return ErrorResponse(http::status::unauthorized, "unauthenticated",
                           "log in first (POST /api/login)", request.version(),
                           false);
    }
  }
  return admitted;
}

std::optional<HttpResponse> CheckFileAccess(const HttpRequest& request,
                                            AuthService& auth, Time now) {
  const std::string_view path = PathOf(Sv(request.target()));
  if (IsPublicFile(path)) return std::nullopt;
  if (auth.Authenticate(Sv(request[http::field::cookie]), now)) {
    return std::nullopt;
  }
  // Pages send the browser to the login page; anything else is refused.
  if (path == "/" || path.ends_with(".html")) {
    HttpResponse res{http::status::see_other, request.version()};
    res.set(http::field::location, "/login.html");
    res.set(http::field::cache_control, "no-store");
    res.keep_alive(request.keep_alive());
    res.prepare_payload();
    return res;
  }
  return ErrorResponse(http::status::unauthorized, "unauthenticated",
                       "log in first", request.version(), request.keep_alive());
}

}  // namespace canary::server
