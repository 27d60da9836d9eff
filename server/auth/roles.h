// Who may do what. Roles are ordered: each includes the one below it.
//   viewer   (rescue team): sees maps, robots, alarms and commands; exports.
//   operator (also) acknowledges alarms and dispatches robots.
//   admin    (also) manages users and robots and reads the audit log.
#ifndef CANARY_SERVER_AUTH_ROLES_H_
#define CANARY_SERVER_AUTH_ROLES_H_

#include <optional>
#include <string_view>

namespace canary::server {

enum class Role { kViewer = 0, kOperator = 1, kAdmin = 2 };

// What a request needs: nothing (the login page and its API), or a session
// with at least a role.
enum class Access { kPublic, kViewer, kOperator, kAdmin };

std::optional<Role> ParseRole(std::string_view name);
std::string_view RoleName(Role role);
std::string_view AccessName(Access access);
// Whether 'role' meets 'access' (kPublic is met by anyone).
bool Allows(Role role, Access access);

}  // namespace canary::server

#endif  // CANARY_SERVER_AUTH_ROLES_H_
