#include "storage/account_store.h"

#include <algorithm>

#include "storage/station_store.h"

namespace canary::storage {
namespace {

constexpr const char* kUserColumns =
    "name, role, password_hash, created_ns, updated_ns, disabled, "
    "failed_logins, locked_until_ns, last_login_ns";

UserRecord ReadUser(const Statement& s) {
  UserRecord u;
  u.name = s.ColumnText(0);
  u.role = s.ColumnText(1);
  u.password_hash = s.ColumnText(2);
  u.created = FromUnixNanoseconds(s.ColumnInt(3));
  u.updated = FromUnixNanoseconds(s.ColumnInt(4));
  u.disabled = s.ColumnInt(5) != 0;
  u.failed_logins = s.ColumnInt(6);
  u.locked_until = FromUnixNanoseconds(s.ColumnInt(7));
  u.last_login = FromUnixNanoseconds(s.ColumnInt(8));
  return u;
}

}  // namespace

Result<AccountStore> AccountStore::Open(const std::string& path) {
  auto db = Database::Open(path);
  if (!db) return Unexpected{db.error()};
  if (auto s = MigrateStationSchema(*db); !s) return Unexpected{s.error()};
  return AccountStore(std::move(db.value()));
}

Status AccountStore::InsertUser(const UserRecord& u) {
  auto stmt = db_.Prepare(std::string("INSERT INTO users (") + kUserColumns +
                          ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, u.name)
      .Bind(2, u.role)
      .Bind(3, u.password_hash)
      .Bind(4, ToUnixNanoseconds(u.created))
      .Bind(5, ToUnixNanoseconds(u.updated))
      .Bind(6, int64_t{u.disabled})
      .Bind(7, u.failed_logins)
      .Bind(8, ToUnixNanoseconds(u.locked_until))
      .Bind(9, ToUnixNanoseconds(u.last_login));
  if (auto s = stmt->Run(); !s) {
    if (db_.LastErrorWasUniqueViolation())
      return MakeError("exists", "user '" + u.name + "' already exists");
    return s;
  }
  return OkStatus();
}

Status AccountStore::UpdateUser(const UserRecord& u) {
  auto stmt = db_.Prepare(
      "UPDATE users SET role = ?, password_hash = ?, updated_ns = ?, "
      "disabled = ?, failed_logins = ?, locked_until_ns = ?, last_login_ns = ? "
      "WHERE name = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, u.role)
      .Bind(2, u.password_hash)
      .Bind(3, ToUnixNanoseconds(u.updated))
      .Bind(4, int64_t{u.disabled})
      .Bind(5, u.failed_logins)
      .Bind(6, ToUnixNanoseconds(u.locked_until))
      .Bind(7, ToUnixNanoseconds(u.last_login))
      .Bind(8, u.name);
  if (auto s = stmt->Run(); !s) return s;
  if (db_.Changes() == 0)
    return MakeError("not_found", "no user '" + u.name + "'");
  return OkStatus();
}

Result<std::optional<UserRecord>> AccountStore::FindUser(
    std::string_view name) {
  auto stmt = db_.Prepare(std::string("SELECT ") + kUserColumns +
                          " FROM users WHERE name = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, name);
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  if (!*row) return std::optional<UserRecord>();
  return std::optional<UserRecord>(ReadUser(*stmt));
}

Result<std::vector<UserRecord>> AccountStore::ListUsers() {
  auto stmt = db_.Prepare(std::string("SELECT ") + kUserColumns +
                          " FROM users ORDER BY name");
  if (!stmt) return Unexpected{stmt.error()};
  std::vector<UserRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    out.push_back(ReadUser(*stmt));
  }
  return out;
}

Status AccountStore::InsertSession(const SessionRecord& s) {
  auto stmt = db_.Prepare(
      "INSERT INTO sessions (token_sha256, user, csrf_token, created_ns, "
      "expires_ns, remote) VALUES (?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, s.token_sha256)
      .Bind(2, s.user)
      .Bind(3, s.csrf_token)
      .Bind(4, ToUnixNanoseconds(s.created))
      .Bind(5, ToUnixNanoseconds(s.expires))
      .Bind(6, s.remote);
  return stmt->Run();
}

Status AccountStore::DeleteSession(std::string_view token_sha256) {
  auto stmt = db_.Prepare("DELETE FROM sessions WHERE token_sha256 = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, token_sha256);
  return stmt->Run();
}

Status AccountStore::DeleteSessionsOf(std::string_view user) {
  auto stmt = db_.Prepare("DELETE FROM sessions WHERE user = ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, user);
  return stmt->Run();
}

Result<std::vector<SessionRecord>> AccountStore::LoadSessions(Time now) {
  {
    auto del = db_.Prepare("DELETE FROM sessions WHERE expires_ns <= ?");
    if (!del) return Unexpected{del.error()};
    del->Bind(1, ToUnixNanoseconds(now));
    // Tidying only: on a read-only database the expired ones are skipped
    // below instead.
    if (auto s = del->Run(); !s && read_only().empty())
      return Unexpected{s.error()};
  }
  auto stmt = db_.Prepare(
      "SELECT token_sha256, user, csrf_token, created_ns, expires_ns, remote "
      "FROM sessions");
  if (!stmt) return Unexpected{stmt.error()};
  std::vector<SessionRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    SessionRecord s;
    s.token_sha256 = stmt->ColumnText(0);
    s.user = stmt->ColumnText(1);
    s.csrf_token = stmt->ColumnText(2);
    s.created = FromUnixNanoseconds(stmt->ColumnInt(3));
    s.expires = FromUnixNanoseconds(stmt->ColumnInt(4));
    s.remote = stmt->ColumnText(5);
    if (s.expires <= now) continue;
    out.push_back(std::move(s));
  }
  return out;
}

Result<int64_t> AccountStore::InsertAudit(const AuditRecord& a) {
  auto stmt = db_.Prepare(
      "INSERT INTO audit (time_ns, actor, action, target, outcome, detail, "
      "remote) VALUES (?, ?, ?, ?, ?, ?, ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, ToUnixNanoseconds(a.time))
      .Bind(2, a.actor)
      .Bind(3, a.action)
      .Bind(4, a.target)
      .Bind(5, a.outcome)
      .Bind(6, a.detail)
      .Bind(7, a.remote);
  if (auto s = stmt->Run(); !s) return Unexpected{s.error()};
  return db_.LastInsertRowId();
}

Result<std::vector<AuditRecord>> AccountStore::ListAudit(
    std::string_view action, int64_t limit, int64_t offset) {
  limit = std::clamp<int64_t>(limit, 1, 1000);
  offset = std::max<int64_t>(offset, 0);
  auto stmt = db_.Prepare(
      "SELECT id, time_ns, actor, action, target, outcome, detail, remote "
      "FROM audit WHERE (? = '' OR action = ?) ORDER BY id DESC LIMIT ? "
      "OFFSET ?");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, action).Bind(2, action).Bind(3, limit).Bind(4, offset);
  std::vector<AuditRecord> out;
  while (true) {
    auto row = stmt->Step();
    if (!row) return Unexpected{row.error()};
    if (!*row) break;
    AuditRecord a;
    a.id = stmt->ColumnInt(0);
    a.time = FromUnixNanoseconds(stmt->ColumnInt(1));
    a.actor = stmt->ColumnText(2);
    a.action = stmt->ColumnText(3);
    a.target = stmt->ColumnText(4);
    a.outcome = stmt->ColumnText(5);
    a.detail = stmt->ColumnText(6);
    a.remote = stmt->ColumnText(7);
    out.push_back(std::move(a));
  }
  return out;
}

Result<int64_t> AccountStore::CountAudit(std::string_view action) {
  auto stmt =
      db_.Prepare("SELECT COUNT(*) FROM audit WHERE (? = '' OR action = ?)");
  if (!stmt) return Unexpected{stmt.error()};
  stmt->Bind(1, action).Bind(2, action);
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  return stmt->ColumnInt(0);
}

}  // namespace canary::storage
