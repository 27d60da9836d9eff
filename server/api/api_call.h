// An API request that passed its access check (the route matched, the
// session, role, CSRF token and origin checked): what its handler is given.
#ifndef CANARY_SERVER_API_API_CALL_H_
#define CANARY_SERVER_API_API_CALL_H_

#include <optional>
#include <string>
#include <vector>

#include "server/api/routes.h"
#include "server/auth/auth_service.h"

namespace canary::server {

struct ApiCall {
  const ApiRoute* route = nullptr;
  std::vector<std::string> params;   // The route's {} segments.
  std::optional<Identity> identity;  // Empty only for public routes.
  std::string remote;
  // Who, for the audit log: the account, or "-" on a public route.
  Actor actor() const { return {identity ? identity->user : "-", remote}; }
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_API_CALL_H_
