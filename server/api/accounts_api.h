// The accounts' routes (docs/api.md): login, logout, the session, one's own
// password, users and the audit log, answered from the AuthService. Slow
// (a password hash takes ~0.1 s and 64 MiB): the station runs them on its
// auth worker, one at a time.
#ifndef CANARY_SERVER_API_ACCOUNTS_API_H_
#define CANARY_SERVER_API_ACCOUNTS_API_H_

#include "common/time.h"
#include "server/api/api_call.h"
#include "server/auth/auth_service.h"
#include "server/net/http_message.h"

namespace canary::server {

// Answers 'call' (a route of RouteId kLogin .. kAudit) at 'now'; a route
// that is not an account route gets a 500 "internal".
HttpResponse AnswerAccountCall(AuthService& auth, const HttpRequest& request,
                               const ApiCall& call, Time now);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ACCOUNTS_API_H_
