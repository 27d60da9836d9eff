// Operator logins and sessions. Thread-safe: network threads look sessions
// up (memory only, cheap); logins verify Argon2id hashes (slow: run them on
// a worker, never a network thread); admin changes and the audit log go to
// the database through this service's own connection.
//
// Sessions: a 256-bit random token in an HttpOnly, SameSite=Strict cookie
// (Secure under TLS) with an absolute expiry. The database keeps only the
// token's SHA-256, so a copy of the file does not log anybody in; sessions
// survive a station restart. Each session has a CSRF token the dashboard
// sends back in X-CSRF-Token on every state-changing request.
//
// Brute force: growing delays per account and address, per address and per
// account (server/auth/login_throttle.h), never a lockout; logins and a
// change of one's own password count alike. Unknown names cost the same
// time and get the same answers as wrong passwords.
#ifndef CANARY_SERVER_AUTH_AUTH_SERVICE_H_
#define CANARY_SERVER_AUTH_AUTH_SERVICE_H_

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/mutex.h"
#include "common/result.h"
#include "common/thread_annotations.h"
#include "common/time.h"
#include "server/auth/login_throttle.h"
#include "server/auth/roles.h"
#include "storage/account_store.h"

namespace canary::server {

struct AuthOptions {
  double session_ttl_s = 12 * 3600;  // One shift.
  LoginThrottleOptions throttle;
  bool secure_cookies = false;  // Set under TLS.
};

inline constexpr std::string_view kSessionCookie = "canary_session";
inline constexpr std::string_view kCsrfHeader = "X-CSRF-Token";

struct Identity {
  std::string user;
  Role role = Role::kViewer;
  std::string session_sha256;
  std::string csrf_token;
  Time expires{};
};

struct LoginResult {
  enum class Code { kOk, kInvalid, kLocked, kRateLimited, kError };
  Code code = Code::kError;
  std::string message;
  double retry_after_s = 0;  // For kLocked and kRateLimited.
  std::string token;         // For kOk: the cookie value, shown once.
  Identity identity;
};

// One change to an account; unset fields stay as they are.
struct UserChange {
  std::optional<Role> role;
  std::optional<bool> disabled;
  std::optional<std::string> password;
  bool unlock = false;
};

// Who did something, for the audit log.
struct Actor {
  std::string name;  // Account name, "cli:USER", or "-".
  std::string remote;
};

// The value of cookie 'name' in a Cookie header, if present.
std::optional<std::string_view> CookieValue(std::string_view header,
                                            std::string_view name);

class AuthService {
 public:
  // Opens the account tables of the station's database at 'db_path' and
  // loads the sessions that have not expired.
  static Result<std::shared_ptr<AuthService>> Open(const std::string& db_path,
                                                   AuthOptions options,
                                                   Time now);

  // The session named by the request's Cookie header, if it is valid.
  std::optional<Identity> Authenticate(std::string_view cookie_header,
                                       Time now) const;
  // Whether session 'session_sha256' is still valid (for open WebSockets).
  bool SessionValid(std::string_view session_sha256, Time now) const;
  // Whether the request's session was ended by an account change (disabled,
  // role changed, password set by an admin or by the user elsewhere) rather
  // than by expiry or logout: what a refused dashboard is told.
  bool SessionEnded(std::string_view cookie_header) const;

  // Checks the password (slow: Argon2id) and opens a session. Audited.
  LoginResult Login(std::string_view name, std::string_view password,
                    const std::string& remote, Time now);
  void Logout(const Identity& identity, const std::string& remote, Time now);
  // Verifies 'current' and sets 'replacement' (slow). Ends the user's other
  // sessions. Errors "invalid", "weak_password" and "rate_limited" (a wrong
  // 'current' counts as a failed login; then '*retry_after_s' is set).
  Status ChangeOwnPassword(const Identity& identity, std::string_view current,
                           std::string_view replacement,
                           const std::string& remote, Time now,
                           double* retry_after_s = nullptr);

  // Set-Cookie values for a new session and for logging out.
  std::string SessionCookieHeader(std::string_view token) const;
  std::string ClearCookieHeader() const;

  // Account administration (slow when a password is set). Errors: "exists",
  // "not_found", "weak_password", "bad_name", "last_admin" (the last enabled
  // admin cannot be demoted or disabled). Audited.
  Status CreateUser(std::string_view name, Role role, std::string_view password,
                    const Actor& actor, Time now);
  Status ChangeUser(std::string_view name, const UserChange& change,
                    const Actor& actor, Time now);
  // With 'now', each account's locked_until is when its logins stop being
  // delayed from every address (the longest running delay).
  Result<std::vector<storage::UserRecord>> ListUsers(
      std::optional<Time> now = std::nullopt);

  // Appends to the audit log; a failure is logged, never thrown.
  void Audit(const Actor& actor, std::string_view action,
             std::string_view target, std::string_view outcome,
             std::string_view detail, Time now);
  Result<std::vector<storage::AuditRecord>> ListAudit(std::string_view action,
                                                      int64_t limit,
                                                      int64_t offset);
  Result<int64_t> CountAudit(std::string_view action);

  // Counters for /api/health.
  uint64_t login_failures() const;
  uint64_t logins_refused() const;  // Locked accounts and addresses.

 private:
  AuthService(storage::AccountStore store, AuthOptions options);
  void AuditLocked(const Actor& actor, std::string_view action,
                   std::string_view target, std::string_view outcome,
                   std::string_view detail, Time now) CANARY_REQUIRES(mutex_);
  // How long a try for 'name' from 'remote' must wait ('user': its record,
  // null for a name without an account).
  LoginThrottle::Wait WaitLocked(const std::string& name,
                                 const std::string& remote,
                                 const storage::UserRecord* user,
                                 Time now) const CANARY_REQUIRES(mutex_);
  // Counts a wrong password; returns what the audit adds (the delay).
  std::string RecordFailureLocked(const std::string& name,
                                  const std::string& remote, bool unknown,
                                  Time now) CANARY_REQUIRES(mutex_);
  // Ends every session of 'user' (its account changed or was disabled);
  // they are remembered as ended, not expired (SessionEnded).
  void DropSessionsOfLocked(std::string_view user) CANARY_REQUIRES(mutex_)
      CANARY_EXCLUDES(sessions_mutex_);
  Result<int64_t> EnabledAdminsLocked() CANARY_REQUIRES(mutex_);

  const AuthOptions options_;
  // mutex_ guards the database connection and the failure counts; a slow
  // write (the pipeline holding SQLite's lock) must not stall session
  // lookups, so sessions_ has its own. Order: mutex_, then sessions_mutex_.
  mutable Mutex mutex_ CANARY_ACQUIRED_BEFORE(sessions_mutex_);
  storage::AccountStore store_ CANARY_GUARDED_BY(mutex_);
  mutable Mutex sessions_mutex_;
  // By token SHA-256.
  std::unordered_map<std::string, Identity> sessions_
      CANARY_GUARDED_BY(sessions_mutex_);
  // Sessions an account change ended, newest last (at most
  // kMaxEndedSessions): a dashboard still holding one is told so, not that
  // it expired.
  std::unordered_set<std::string> ended_sessions_
      CANARY_GUARDED_BY(sessions_mutex_);
  std::deque<std::string> ended_order_ CANARY_GUARDED_BY(sessions_mutex_);
  LoginThrottle throttle_ CANARY_GUARDED_BY(mutex_);
  uint64_t login_failures_ CANARY_GUARDED_BY(mutex_) = 0;
  uint64_t logins_refused_ CANARY_GUARDED_BY(mutex_) = 0;
};

// Whether 'name' is a valid account name: 1..32 of [A-Za-z0-9_.-].
bool IsValidUserName(std::string_view name);

}  // namespace canary::server

#endif  // CANARY_SERVER_AUTH_AUTH_SERVICE_H_
