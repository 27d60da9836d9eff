// Operator accounts, their sessions and the audit log. Its own SQLite
// connection on the station's file (WAL lets it write beside the pipeline's
// connection); use from one thread at a time.
#ifndef CANARY_STORAGE_ACCOUNT_STORE_H_
#define CANARY_STORAGE_ACCOUNT_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"
#include "common/time.h"
#include "storage/sqlite/database.h"

namespace canary::storage {

struct UserRecord {
  std::string name;
  std::string role;           // "viewer", "operator" or "admin".
  std::string password_hash;  // Argon2id, in libsodium's encoded form.
  Time created{};
  Time updated{};
  bool disabled = false;
  int64_t failed_logins = 0;  // Since the last successful login.
  Time locked_until{};        // Logins refused before this time.
  Time last_login{};
};

struct SessionRecord {
  std::string token_sha256;  // The cookie itself is never stored.
  std::string user;
  std::string csrf_token;
  Time created{};
  Time expires{};
  std::string remote;  // Address it logged in from.
};

struct AuditRecord {
  int64_t id = 0;  // Assigned on insert.
  Time time{};
  std::string actor;    // Account name, "cli:USER" or "-" when unknown.
  std::string action;   // "login", "command", "alarm_ack", ...
  std::string target;   // What it acted on: a user, robot or alarm id.
  std::string outcome;  // "ok", "denied" or "failed".
  std::string detail;
  std::string remote;
};

class AccountStore {
 public:
  // Opens the station's database at 'path' (migrating it if needed).
  static Result<AccountStore> Open(const std::string& path);

  // Error "exists" if the name is taken.
  Status InsertUser(const UserRecord& user);
  // Every field but name and created. Error "not_found".
  Status UpdateUser(const UserRecord& user);
  Result<std::optional<UserRecord>> FindUser(std::string_view name);
  Result<std::vector<UserRecord>> ListUsers();  // By name.

  Status InsertSession(const SessionRecord& session);
  Status DeleteSession(std::string_view token_sha256);
  // Ends every session of 'user' (disabled, demoted or new password).
  Status DeleteSessionsOf(std::string_view user);
  // Deletes sessions that expired before 'now' and returns the rest.
  Result<std::vector<SessionRecord>> LoadSessions(Time now);

  Result<int64_t> InsertAudit(const AuditRecord& entry);
  // Newest first; 'action' empty for all. 'limit' 1..1000.
  Result<std::vector<AuditRecord>> ListAudit(std::string_view action,
                                             int64_t limit, int64_t offset);
  Result<int64_t> CountAudit(std::string_view action);

  // Why the database was opened read-only ("" when it takes writes; see
  // Database::Open).
  const std::string& read_only() const { return db_.read_only(); }

 private:
  explicit AccountStore(Database db) : db_(std::move(db)) {}
  Database db_;
};

}  // namespace canary::storage

#endif  // CANARY_STORAGE_ACCOUNT_STORE_H_
