#include "storage/sqlite/database.h"

#include <sqlite3.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <utility>
#include <vector>

namespace canary::storage {
namespace {

Unexpected SqlError(sqlite3* db, std::string_view what) {
  return MakeError("sqlite_error",
                   std::string(what) + ": " + (db ? sqlite3_errmsg(db) : "?"));
}

bool IsLockError(int rc) {
  return (rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED;
}

Unexpected GateClosed() {
  return MakeError("busy",
                   "database locked by another connection (writes paused, "
                   "retried shortly)");
}

}  // namespace

Statement::Statement(Statement&& o) noexcept
    : db_(std::exchange(o.db_, nullptr)),
      stmt_(std::exchange(o.stmt_, nullptr)),
      gate_(std::exchange(o.gate_, nullptr)),
      bind_error_(std::move(o.bind_error_)) {}
Statement& Statement::operator=(Statement&& o) noexcept {
  if (this != &o) {
    if (stmt_) sqlite3_finalize(stmt_);
    db_ = std::exchange(o.db_, nullptr);
    stmt_ = std::exchange(o.stmt_, nullptr);
    gate_ = std::exchange(o.gate_, nullptr);
    bind_error_ = std::move(o.bind_error_);
  }
  return *this;
}
Statement::~Statement() {
  if (stmt_) sqlite3_finalize(stmt_);
}

Statement& Statement::Bind(int index, int64_t value) {
  if (sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK &&
      bind_error_.empty()) {
    bind_error_ = sqlite3_errmsg(db_);
  }
  return *this;
}
Statement& Statement::Bind(int index, double value) {
  if (sqlite3_bind_double(stmt_, index, value) != SQLITE_OK &&
      bind_error_.empty()) {
    bind_error_ = sqlite3_errmsg(db_);
  }
  return *this;
}
Statement& Statement::Bind(int index, std::optional<double> value) {
  if (value) return Bind(index, *value);
  if (sqlite3_bind_null(stmt_, index) != SQLITE_OK && bind_error_.empty()) {
    bind_error_ = sqlite3_errmsg(db_);
  }
  return *this;
}
Statement& Statement::Bind(int index, std::string_view value) {
  if (sqlite3_bind_text(stmt_, index, value.data(),
                        static_cast<int>(value.size()),
                        SQLITE_TRANSIENT) != SQLITE_OK &&
      bind_error_.empty()) {
    bind_error_ = sqlite3_errmsg(db_);
  }
  return *this;
}

Result<bool> Statement::Step() {
  if (!bind_error_.empty())
    return MakeError("sqlite_error", "bind: " + bind_error_);
  const bool writes = gate_ != nullptr && sqlite3_stmt_readonly(stmt_) == 0;
  if (writes && gate_->Closed()) return GateClosed();
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  if (writes && IsLockError(rc)) gate_->Close();
  return SqlError(db_, "step");
}

Status Statement::Run() {
  while (true) {
    auto r = Step();
    if (!r) return Unexpected{r.error()};
    if (!*r) return OkStatus();
  }
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_error_.clear();
}

int64_t Statement::ColumnInt(int index) const {
  return sqlite3_column_int64(stmt_, index);
}
double Statement::ColumnDouble(int index) const {
  return sqlite3_column_double(stmt_, index);
}
std::optional<double> Statement::ColumnOptionalDouble(int index) const {
  if (sqlite3_column_type(stmt_, index) == SQLITE_NULL) return std::nullopt;
  return sqlite3_column_double(stmt_, index);
}
std::string Statement::ColumnText(int index) const {
  const auto* p = sqlite3_column_text(stmt_, index);
  return p ? std::string(
                 reinterpret_cast<const char*>(p),
                 static_cast<std::size_t>(sqlite3_column_bytes(stmt_, index)))
           : std::string();
}

Result<Database> Database::OpenWith(const std::string& path, int flags,
                                    bool writable, int* failed_code) {
  sqlite3* raw = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &raw, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  Database db(raw, path);
  const auto failed = [&](Unexpected e) {
    if (failed_code != nullptr)
      *failed_code = raw ? (sqlite3_extended_errcode(raw) & 0xff) : rc;
    return e;
  };
  if (rc != SQLITE_OK) return failed(SqlError(raw, "open " + path));
  sqlite3_busy_timeout(raw, 5000);
  std::vector<const char*> pragmas = {"PRAGMA foreign_keys=ON"};
  if (writable) {
    pragmas.insert(pragmas.begin(),
                   {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL"});
  }
  for (const char* pragma : pragmas) {
    // journal_mode returns a row, so step rather than exec-and-ignore.
    auto stmt = db.Prepare(pragma);
    if (!stmt) return failed(Unexpected{stmt.error()});
    if (auto s = stmt->Run(); !s) return failed(Unexpected{s.error()});
  }
  if (!writable) {
    // Reading at all is what makes it usable.
    auto stmt = db.Prepare("SELECT count(*) FROM sqlite_schema");
    if (!stmt) return failed(Unexpected{stmt.error()});
    if (auto s = stmt->Step(); !s) return failed(Unexpected{s.error()});
  }
  return db;
}

Result<Database> Database::Open(const std::string& path) {
  int code = SQLITE_OK;
  auto db =
      OpenWith(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, true, &code);
  std::error_code ec;
  if (db || path == ":memory:" || !std::filesystem::is_regular_file(path, ec))
    return db;
  // Only what a disk that refuses writes says; a lock held at this moment
  // (SQLITE_BUSY) or a lack of memory is not a reason to run read-only.
  if (code != SQLITE_READONLY && code != SQLITE_CANTOPEN &&
      code != SQLITE_IOERR && code != SQLITE_FULL && code != SQLITE_PERM) {
    return db;
  }
  // The URI form, so that the path's own characters are not options.
  std::string uri = "file:";
  for (const unsigned char c : path) {
    if (std::isalnum(c) || c == '/' || c == '.' || c == '-' || c == '_') {
      uri.push_back(static_cast<char>(c));
    } else {
      char hex[4];
      std::snprintf(hex, sizeof(hex), "%%%02X", c);
      uri += hex;
    }
  }
  const int ro = SQLITE_OPEN_READONLY | SQLITE_OPEN_URI;
  auto read_only = OpenWith(uri + "?mode=ro", ro, false, nullptr);
  if (!read_only)
    read_only = OpenWith(uri + "?mode=ro&immutable=1", ro, false, nullptr);
  if (!read_only) return db;  // The first reason is the one to tell.
  read_only->read_only_ = db.error().message;
  return read_only;
}

Database::Database(Database&& o) noexcept
    : db_(std::exchange(o.db_, nullptr)),
      path_(std::move(o.path_)),
      read_only_(std::move(o.read_only_)),
      gate_(std::move(o.gate_)) {}
Database& Database::operator=(Database&& o) noexcept {
  if (this != &o) {
    if (db_) sqlite3_close(db_);
    db_ = std::exchange(o.db_, nullptr);
    path_ = std::move(o.path_);
    read_only_ = std::move(o.read_only_);
    gate_ = std::move(o.gate_);
  }
  return *this;
}
Database::~Database() {
  if (db_) {
    sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr,
                              nullptr);
    sqlite3_close(db_);
  }
}

Status Database::Exec(std::string_view sql) {
  char* err = nullptr;
  const std::string text(sql);
  // Schema statements and transactions: writes, all of them (a ROLLBACK
  // must still go through).
  const bool rollback = text.rfind("ROLLBACK", 0) == 0;
  if (!rollback && gate_ && gate_->Closed()) return GateClosed();
  if (const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &err);
      rc != SQLITE_OK) {
    if (IsLockError(rc) && gate_) gate_->Close();
    std::string message = err ? err : "unknown error";
    sqlite3_free(err);
    return MakeError("sqlite_error", message);
  }
  return OkStatus();
}

Result<Statement> Database::Prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt,
                         nullptr) != SQLITE_OK) {
    return SqlError(db_, "prepare");
  }
  return Statement(db_, stmt, gate_.get());
}

Result<int64_t> Database::UserVersion() {
  auto stmt = Prepare("PRAGMA user_version");
  if (!stmt) return Unexpected{stmt.error()};
  auto row = stmt->Step();
  if (!row) return Unexpected{row.error()};
  return *row ? stmt->ColumnInt(0) : 0;
}

bool Database::LastErrorWasUniqueViolation() const {
  const int rc = sqlite3_extended_errcode(db_);
  return rc == SQLITE_CONSTRAINT_UNIQUE || rc == SQLITE_CONSTRAINT_PRIMARYKEY;
}

int64_t Database::LastInsertRowId() const {
  return sqlite3_last_insert_rowid(db_);
}

int64_t Database::Changes() const { return sqlite3_changes64(db_); }

void Database::SetLockWaits(std::chrono::milliseconds busy_timeout,
                            std::chrono::milliseconds write_backoff) {
  sqlite3_busy_timeout(db_, static_cast<int>(busy_timeout.count()));
  gate_->backoff = write_backoff;
}

Status Database::Checkpoint() {
  if (sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_TRUNCATE,
                                nullptr, nullptr) != SQLITE_OK) {
    return SqlError(db_, "checkpoint");
  }
  return OkStatus();
}

Transaction::Transaction(Database& db)
    : db_(db), begin_(db.Exec("BEGIN IMMEDIATE")) {}
Transaction::~Transaction() {
  if (!done_ && begin_) (void)db_.Exec("ROLLBACK");
}
Status Transaction::Commit() {
  if (!begin_) return begin_;
  done_ = true;
  return db_.Exec("COMMIT");
}

}  // namespace canary::storage
