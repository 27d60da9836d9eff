// The door of /api/ and of the dashboard's files: every request is matched
// against the reviewed route table (server/api/routes.h) and its access is
// checked here, before any handler runs: the login session, the role, the
// page's origin and the per-session CSRF token (docs/api.md § Access). A
// refusal is an answer, never an exception. Any thread (AuthService is
// thread-safe).
#ifndef CANARY_SERVER_API_API_GATE_H_
#define CANARY_SERVER_API_API_GATE_H_

#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include "common/time.h"
#include "server/api/api_call.h"
#include "server/api/routes.h"
#include "server/auth/auth_service.h"
#include "server/net/http_message.h"
#include "server/net/websocket_session.h"

namespace canary::server {

// The request's path: its target without the query.
std::string_view PathOf(std::string_view target);

// Whether a browser request comes from the station's own page: its Origin
// is this host's, over TLS when the port serves TLS.
bool SameOrigin(const HttpRequest& request, bool tls);

// The routes answered by the accounts worker (logins, sessions, users,
// audit): Argon2id is slow, so they run off the pipeline, one at a time.
bool IsAccountRoute(RouteId id);

// Files the login page needs before anybody has logged in.
bool IsPublicFile(std::string_view path);

// An /api/ request, admitted (the call: route, parameters, who and from
// where) or answered: 401 "unauthenticated" or "session_ended" without a
// valid session (for every path, known or not: nobody learns which
// endpoints exist before logging in), 404 "not_found" and 405
// "method_not_allowed", 403 "forbidden" for a role that may not (audited
// when it tried to change something), "cross_origin" and "csrf" for a
// state-changing request from another page or without the session's token.
// 'tls': the port serves TLS. Cost: a session lookup and the route match.
std::variant<ApiCall, HttpResponse> AdmitApiRequest(const HttpRequest& request,
                                                    const std::string& remote,
                                                    AuthService& auth, bool tls,
                                                    Time now);

// A WebSocket upgrade the station will take: which channel, its limits, and
// for a dashboard who is watching.
struct UpgradeAdmission {
  ChannelKind kind = ChannelKind::kRobot;
  WebSocketLimits limits;
  std::optional<Identity> viewer;  // /live only.
};

// An upgrade request, admitted or answered. /robot: small frames and little
// work in flight until its hello is accepted (nobody can make the station
// hold 32 x 4 MiB for a link that will be refused), a 10 s idle timeout (a
// lost robot seen quickly); refused with 403 when it carries an Origin (a
// page in the operator's browser posing as a robot; robots send none).
// /live: a valid session (else 401) from this station's own page (else 403).
// Anything else 404. The limits per address are the link registry's to
// check after this. Cost: a session lookup.
std::variant<UpgradeAdmission, HttpResponse> AdmitUpgrade(
    const HttpRequest& request, AuthService& auth, bool tls, Time now);

// Limits of a robot link before its hello is accepted: a hello fits 64 KiB.
inline constexpr std::size_t kPreHelloMaxMessageBytes = 64 * 1024;
inline constexpr int kPreHelloMessagesInFlight = 2;

// A file of the dashboard: none when it may be served (a public file, or a
// valid session); else pages redirect to the login page (303) and anything
// else is 401 "unauthenticated".
std::optional<HttpResponse> CheckFileAccess(const HttpRequest& request,
                                            AuthService& auth, Time now);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_API_GATE_H_
