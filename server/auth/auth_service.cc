#include "server/auth/auth_service.h"

#include <algorithm>
#include <cmath>

#include "common/logging.h"
#include "common/security/token.h"
#include "server/auth/password.h"

namespace canary::server {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  return s;
}

constexpr std::string_view kInvalidLogin = "invalid name or password";
// Ended sessions remembered (a session id is 32 bytes of hash; 4096 of
// them is the dashboards of a large incident many times over).
constexpr std::size_t kMaxEndedSessions = 4096;

}  // namespace

std::optional<std::string_view> CookieValue(std::string_view header,
                                            std::string_view name) {
  std::size_t pos = 0;
  while (pos <= header.size()) {
    const auto semi = header.find(';', pos);
    const std::string_view part = Trim(header.substr(
        pos,
        semi == std::string_view::npos ? std::string_view::npos : semi - pos));
    const auto eq = part.find('=');
    if (eq != std::string_view::npos && Trim(part.substr(0, eq)) == name)
      return Trim(part.substr(eq + 1));
    if (semi == std::string_view::npos) break;
    pos = semi + 1;
  }
  return std::nullopt;
}

bool IsValidUserName(std::string_view name) {
  if (name.empty() || name.size() > 32) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
           (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
  });
}

AuthService::AuthService(storage::AccountStore store, AuthOptions options)
    : options_(options), store_(std::move(store)) {}

Result<std::shared_ptr<AuthService>> AuthService::Open(
    const std::string& db_path, AuthOptions options, Time now) {
  auto store = storage::AccountStore::Open(db_path);
  if (!store) return Unexpected{store.error()};
  std::shared_ptr<AuthService> service(
      new AuthService(std::move(store.value()), options));
  // Nobody else has it yet; the locks are for the analysis.
  MutexLock lock(service->mutex_);
  MutexLock sessions_lock(service->sessions_mutex_);
  auto sessions = service->store_.LoadSessions(now);
  if (!sessions) return Unexpected{sessions.error()};
  auto users = service->store_.ListUsers();
  if (!users) return Unexpected{users.error()};
  for (const auto& s : *sessions) {
    const auto user = std::find_if(
        users->begin(), users->end(),
        [&](const storage::UserRecord& u) { return u.name == s.user; });
    if (user == users->end() || user->disabled) continue;
    const auto role = ParseRole(user->role);
    if (!role) continue;
    service->sessions_[s.token_sha256] =
        Identity{s.user, *role, s.token_sha256, s.csrf_token, s.expires};
  }
  return service;
}

std::optional<Identity> AuthService::Authenticate(
    std::string_view cookie_header, Time now) const {
  const auto token = CookieValue(cookie_header, kSessionCookie);
  if (!token || token->size() != 64) return std::nullopt;
  const std::string sha = security::Sha256Hex(*token);
  MutexLock lock(sessions_mutex_);
  const auto it = sessions_.find(sha);
  if (it == sessions_.end() || it->second.expires <= now) return std::nullopt;
  return it->second;
}

bool AuthService::SessionEnded(std::string_view cookie_header) const {
  const auto token = CookieValue(cookie_header, kSessionCookie);
  if (!token || token->size() != 64) return false;
  const std::string sha = security::Sha256Hex(*token);
  MutexLock lock(sessions_mutex_);
  return ended_sessions_.contains(sha);
}

bool AuthService::SessionValid(std::string_view session_sha256,
                               Time now) const {
  MutexLock lock(sessions_mutex_);
  const auto it = sessions_.find(std::string(session_sha256));
  return it != sessions_.end() && it->second.expires > now;
}

LoginResult AuthService::Login(std::string_view name, std::string_view password,
                               const std::string& remote, Time now) {
  LoginResult result;
  const std::string user_name(name);
  const Actor actor{IsValidUserName(name) ? user_name : "-", remote};
  // A name no account can have is throttled (and logged) as "-": it must
  // not cost memory or log lines its own size.
  const std::string& throttle_key = actor.name;
  std::string hash;
  bool known = false, disabled = false;
  {
    MutexLock lock(mutex_);
    std::optional<storage::UserRecord> user;
    if (IsValidUserName(name)) {
      auto found = store_.FindUser(name);
      if (!found) {
        result.message = "cannot read accounts: " + found.error().message;
        return result;
      }
      user = std::move(*found);
    }
    if (user) {
      known = true;
      disabled = user->disabled;
      hash = user->password_hash;
    }
    const auto wait =
        WaitLocked(throttle_key, remote, user ? &*user : nullptr, now);
    if (wait.seconds > 0) {
      logins_refused_++;
      result.retry_after_s = std::ceil(wait.seconds);
      const std::string in =
          std::to_string(static_cast<int>(result.retry_after_s)) + " s";
      if (wait.tier == LoginThrottle::Tier::kAddress) {
        AuditLocked(actor, "login", user_name, "denied",
                    "too many failed logins from this address", now);
        result.code = LoginResult::Code::kRateLimited;
        result.message =
            "too many failed logins from this address; try again in " + in;
      } else {
        AuditLocked(actor, "login", user_name, "denied",
                    "logins for this account delayed", now);
        result.code = LoginResult::Code::kLocked;
        result.message =
            "too many failed logins for this account; try again in " + in;
      }
      return result;
    }
  }
  // The slow part, outside the lock. Unknown names verify against a dummy
  // hash so they take as long as real ones.
  const bool password_ok =
      VerifyPassword(known ? hash : DummyPasswordHash(), password);
  MutexLock lock(mutex_);
  if (!password_ok || !known || disabled) {
    login_failures_++;
    std::string detail = !known         ? "unknown user"
                         : !password_ok ? "wrong password"
                                        : "account disabled";
    detail += RecordFailureLocked(throttle_key, remote, !known, now);
    AuditLocked(actor, "login", user_name, "failed", detail, now);
    result.code = LoginResult::Code::kInvalid;
    result.message = std::string(kInvalidLogin);
    return result;
  }
  auto user = store_.FindUser(name);
  auto token = security::GenerateToken();
  auto csrf = security::GenerateToken();
  if (!user || !user->has_value() || !token || !csrf) {
    result.message = "cannot open a session";
    return result;
  }
  const auto role = ParseRole((*user)->role).value_or(Role::kViewer);
  storage::UserRecord u = **user;
  u.failed_logins = 0;
  u.locked_until = Time{};
  u.last_login = now;
  throttle_.Succeeded(u.name, remote);
  storage::SessionRecord session{
      security::Sha256Hex(*token),        u.name, *csrf, now,
      After(now, options_.session_ttl_s), remote};
  if (auto s = store_.InsertSession(session); !s) {
    // A full or read-only disk must not keep an operator off the dashboard
    // in an emergency: the session lives in memory until a restart.
    CANARY_LOG(Warning) << "session of '" << u.name
                        << "' kept in memory only (it ends if the station "
                           "restarts): "
                        << s.error().message;
  }
  if (auto s = store_.UpdateUser(u); !s)
    CANARY_LOG(Error) << "cannot record a login: " << s.error().message;
  Identity identity{u.name, role, session.token_sha256, *csrf, session.expires};
  {
    MutexLock sessions_lock(sessions_mutex_);
    sessions_[session.token_sha256] = identity;
  }
  AuditLocked(actor, "login", u.name, "ok",
              "role " + std::string(RoleName(role)), now);
  result.code = LoginResult::Code::kOk;
  result.token = *token;
  result.identity = std::move(identity);
  return result;
}

void AuthService::Logout(const Identity& identity, const std::string& remote,
                         Time now) {
  MutexLock lock(mutex_);
  {
    MutexLock sessions_lock(sessions_mutex_);
    sessions_.erase(identity.session_sha256);
  }
  if (auto s = store_.DeleteSession(identity.session_sha256); !s)
    CANARY_LOG(Error) << "cannot delete a session: " << s.error().message;
  AuditLocked({identity.user, remote}, "logout", identity.user, "ok", "", now);
}

Status AuthService::ChangeOwnPassword(const Identity& identity,
                                      std::string_view current,
                                      std::string_view replacement,
                                      const std::string& remote, Time now,
                                      double* retry_after_s) {
  if (auto s = CheckPasswordPolicy(replacement, {identity.user}); !s) return s;
  std::string hash;
  {
    MutexLock lock(mutex_);
    auto user = store_.FindUser(identity.user);
    if (!user) return Unexpected{user.error()};
    if (!user->has_value()) return MakeError("not_found", "no such account");
    hash = (*user)->password_hash;
    // The same delays as a login: a stolen session must not become a way
    // around them.
    const auto wait = WaitLocked(identity.user, remote, &**user, now);
    if (wait.seconds > 0) {
      logins_refused_++;
      if (retry_after_s != nullptr) *retry_after_s = std::ceil(wait.seconds);
      AuditLocked({identity.user, remote}, "password", identity.user, "denied",
                  "too many wrong passwords", now);
      return MakeError(
          "rate_limited",
          "too many wrong passwords; try again in " +
              std::to_string(static_cast<int>(std::ceil(wait.seconds))) + " s");
    }
  }
  if (!VerifyPassword(hash, current)) {
    MutexLock lock(mutex_);
    login_failures_++;
    const std::string detail =
        "wrong current password" +
        RecordFailureLocked(identity.user, remote, false, now);
    AuditLocked({identity.user, remote}, "password", identity.user, "failed",
                detail, now);
    return MakeError("invalid", "the current password is wrong");
  }
  auto new_hash = HashPassword(replacement);
  if (!new_hash) return Unexpected{new_hash.error()};
  MutexLock lock(mutex_);
  auto user = store_.FindUser(identity.user);
  if (!user) return Unexpected{user.error()};
  if (!user->has_value()) return MakeError("not_found", "no such account");
  storage::UserRecord u = **user;
  u.password_hash = *new_hash;
  u.updated = now;
  if (auto s = store_.UpdateUser(u); !s) return s;
  // Other sessions of this account end; this one stays.
  const Identity keep = identity;
  DropSessionsOfLocked(identity.user);
  storage::SessionRecord session{keep.session_sha256, keep.user,
                                 keep.csrf_token,     now,
                                 keep.expires,        remote};
  if (auto s = store_.InsertSession(session); s) {
    MutexLock sessions_lock(sessions_mutex_);
    sessions_[keep.session_sha256] = keep;
    ended_sessions_.erase(keep.session_sha256);  // It goes on.
  }
  AuditLocked({identity.user, remote}, "password", identity.user, "ok", "",
              now);
  return OkStatus();
}

std::string AuthService::SessionCookieHeader(std::string_view token) const {
  std::string v = std::string(kSessionCookie) + "=" + std::string(token) +
                  "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" +
                  std::to_string(static_cast<int64_t>(options_.session_ttl_s));
  if (options_.secure_cookies) v += "; Secure";
  return v;
}

std::string AuthService::ClearCookieHeader() const {
  std::string v = std::string(kSessionCookie) +
                  "=; Path=/; HttpOnly; SameSite=Strict; Max-Age=0";
  if (options_.secure_cookies) v += "; Secure";
  return v;
}

Result<int64_t> AuthService::EnabledAdminsLocked() {
  auto users = store_.ListUsers();
  if (!users) return Unexpected{users.error()};
  return std::count_if(users->begin(), users->end(),
                       [](const storage::UserRecord& u) {
                         return u.role == "admin" && !u.disabled;
                       });
}

Status AuthService::CreateUser(std::string_view name, Role role,
                               std::string_view password, const Actor& actor,
                               Time now) {
  const std::string target(name);
  if (!IsValidUserName(name)) {
    return MakeError("bad_name", "account names are 1..32 of [A-Za-z0-9_.-]");
  }
  if (auto s = CheckPasswordPolicy(password, {std::string(name)}); !s) return s;
  auto hash = HashPassword(password);
  if (!hash) return Unexpected{hash.error()};
  storage::UserRecord u;
  u.name = target;
  u.role = std::string(RoleName(role));
  u.password_hash = *hash;
  u.created = u.updated = now;
  MutexLock lock(mutex_);
  auto s = store_.InsertUser(u);
  AuditLocked(actor, "user_create", target, s ? "ok" : "failed",
              s ? "role " + u.role : s.error().message, now);
  return s;
}

Status AuthService::ChangeUser(std::string_view name, const UserChange& change,
                               const Actor& actor, Time now) {
  const std::string target(name);
  std::optional<std::string> new_hash;
  if (change.password) {
    if (auto s = CheckPasswordPolicy(*change.password, {target}); !s) return s;
    auto hash = HashPassword(*change.password);
    if (!hash) return Unexpected{hash.error()};
    new_hash = *hash;
  }
  MutexLock lock(mutex_);
  auto found = store_.FindUser(name);
  if (!found) return Unexpected{found.error()};
  if (!found->has_value())
    return MakeError("not_found", "no account '" + target + "'");
  storage::UserRecord u = **found;
  const bool was_admin = u.role == "admin" && !u.disabled;
  std::vector<std::string> what;
  bool ends_sessions = new_hash.has_value();
  if (change.role && RoleName(*change.role) != u.role) {
    ends_sessions = true;
    what.push_back("role " + u.role + " -> " +
                   std::string(RoleName(*change.role)));
    u.role = std::string(RoleName(*change.role));
  }
  if (change.disabled && *change.disabled != u.disabled) {
    ends_sessions = true;
    u.disabled = *change.disabled;
    what.push_back(u.disabled ? "disabled" : "enabled");
  }
  if (new_hash) {
    u.password_hash = *new_hash;
    what.push_back("password set");
  }
  if (change.unlock) {
    u.locked_until = Time{};
    u.failed_logins = 0;
    throttle_.Forget(u.name);
    what.push_back("unlocked");
  }
  const bool is_admin = u.role == "admin" && !u.disabled;
  if (was_admin && !is_admin) {
    auto admins = EnabledAdminsLocked();
    if (!admins) return Unexpected{admins.error()};
    if (*admins <= 1) {
      AuditLocked(actor, "user_change", target, "denied",
                  "would leave no enabled admin", now);
      return MakeError("last_admin",
                       "'" + target + "' is the last enabled admin");
    }
  }
  u.updated = now;
  std::string detail;
  for (const auto& w : what) detail += (detail.empty() ? "" : ", ") + w;
  if (detail.empty()) detail = "no change";
  auto s = store_.UpdateUser(u);
  if (s && ends_sessions) {
    // A new role, a disabled account or a new password ends its sessions
    // (and closes its dashboards): nobody keeps rights they lost.
    DropSessionsOfLocked(target);
  }
  AuditLocked(actor, "user_change", target, s ? "ok" : "failed",
              s ? detail : s.error().message, now);
  return s;
}

void AuthService::DropSessionsOfLocked(std::string_view user) {
  MutexLock sessions_lock(sessions_mutex_);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (it->second.user != user) {
      ++it;
      continue;
    }
    if (ended_sessions_.insert(it->first).second)
      ended_order_.push_back(it->first);
    it = sessions_.erase(it);
  }
  while (ended_order_.size() > kMaxEndedSessions) {
    ended_sessions_.erase(ended_order_.front());
    ended_order_.pop_front();
  }
  if (auto s = store_.DeleteSessionsOf(user); !s)
    CANARY_LOG(Error) << "cannot end sessions: " << s.error().message;
}

Result<std::vector<storage::UserRecord>> AuthService::ListUsers(
    std::optional<Time> now) {
  MutexLock lock(mutex_);
  auto users = store_.ListUsers();
  if (!users || !now) return users;
  for (auto& u : *users)
    u.locked_until =
        std::max(u.locked_until, throttle_.DelayedUntil(u.name, *now));
  return users;
}

LoginThrottle::Wait AuthService::WaitLocked(const std::string& name,
                                            const std::string& remote,
                                            const storage::UserRecord* user,
                                            Time now) const {
  LoginThrottle::Wait wait =
      throttle_.Check(name, remote, user == nullptr, now);
  if (user != nullptr && user->locked_until > now) {
    const double s = SecondsBetween(now, user->locked_until);
    if (s > wait.seconds) wait = {s, LoginThrottle::Tier::kAccount};
  }
  return wait;
}

std::string AuthService::RecordFailureLocked(const std::string& name,
                                             const std::string& remote,
                                             bool unknown, Time now) {
  throttle_.Failed(name, remote, unknown, now);
  double account_delay_s = 0;
  if (!unknown) {
    // The account tier lives in the record, where a console unlock reaches
    // it.
    auto user = store_.FindUser(name);
    if (user && user->has_value()) {
      storage::UserRecord u = **user;
      // locked_until is the last failure plus its delay: a count that old
      // is forgotten, as the throttle forgets names without an account.
      if (u.failed_logins > 0 && SecondsBetween(u.locked_until, now) >
                                     throttle_.options().forget_after_s) {
        u.failed_logins = 0;
      }
      u.failed_logins++;
      account_delay_s = ThrottleDelayS(throttle_.options().account,
                                       static_cast<int>(u.failed_logins));
      u.locked_until = After(now, account_delay_s);
      if (auto s = store_.UpdateUser(u); !s)
        CANARY_LOG(Error) << "cannot record a failed login: "
                          << s.error().message;
    }
  }
  const auto wait = throttle_.Check(name, remote, unknown, now);
  const double delay_s = std::max(wait.seconds, account_delay_s);
  if (delay_s <= 0) return "";
  CANARY_LOG(Warning) << "failed logins for '" << name << "' (last from "
                      << remote << "): next try in " << std::ceil(delay_s)
                      << " s";
  return "; next try delayed " +
         std::to_string(static_cast<int>(std::ceil(delay_s))) + " s";
}

void AuthService::Audit(const Actor& actor, std::string_view action,
                        std::string_view target, std::string_view outcome,
                        std::string_view detail, Time now) {
  MutexLock lock(mutex_);
  AuditLocked(actor, action, target, outcome, detail, now);
}

void AuthService::AuditLocked(const Actor& actor, std::string_view action,
                              std::string_view target, std::string_view outcome,
                              std::string_view detail, Time now) {
  storage::AuditRecord a;
  a.time = now;
  a.actor = actor.name.empty() ? "-" : actor.name;
  a.action = std::string(action);
  a.target = std::string(target.substr(0, 128));
  a.outcome = std::string(outcome);
  a.detail = std::string(detail.substr(0, 512));
  a.remote = actor.remote;
  if (auto s = store_.InsertAudit(a); !s) {
    CANARY_LOG(Error) << "audit log write failed (" << a.actor << " "
                      << a.action << " " << a.target
                      << "): " << s.error().message;
  }
}

Result<std::vector<storage::AuditRecord>> AuthService::ListAudit(
    std::string_view action, int64_t limit, int64_t offset) {
  MutexLock lock(mutex_);
  return store_.ListAudit(action, limit, offset);
}

Result<int64_t> AuthService::CountAudit(std::string_view action) {
  MutexLock lock(mutex_);
  return store_.CountAudit(action);
}

uint64_t AuthService::login_failures() const {
  MutexLock lock(mutex_);
  return login_failures_;
}

uint64_t AuthService::logins_refused() const {
  MutexLock lock(mutex_);
  return logins_refused_;
}

}  // namespace canary::server
