// A thin RAII layer over SQLite: prepared statements only, errors as values.
// One Database per thread (SQLite connections are not shared across threads
// here); WAL mode lets readers in other connections run alongside the writer.
#ifndef CANARY_STORAGE_SQLITE_DATABASE_H_
#define CANARY_STORAGE_SQLITE_DATABASE_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "common/result.h"

struct sqlite3;
struct sqlite3_stmt;

namespace canary::storage {

// A connection's writes while another connection (another process holding
// BEGIN EXCLUSIVE, a backup tool) has the write lock: after a write found
// the lock taken, writes fail at once ("busy") for 'backoff' instead of
// each waiting out SQLite's busy timeout, so a thread that must stay live
// (the station's pipeline) loses one short wait per backoff, not seconds
// per write. Reads are never held back (WAL lets them run).
struct WriteGate {
  std::chrono::steady_clock::duration backoff{};
  std::chrono::steady_clock::time_point closed_until{};
  // Whether writes fail now without trying; the error they get.
  bool Closed() const {
    return backoff.count() > 0 &&
           std::chrono::steady_clock::now() < closed_until;
  }
  void Close() { closed_until = std::chrono::steady_clock::now() + backoff; }
};

// What a nullable column gets: NULL when the value is not known.
inline std::optional<double> OrNull(bool known, double v) {
  return known ? std::optional<double>(v) : std::nullopt;
}

class Statement {
 public:
  Statement(Statement&&) noexcept;
  Statement& operator=(Statement&&) noexcept;
  ~Statement();

  // Parameters are 1-based, as in SQLite.
  Statement& Bind(int index, int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view value);
  // NULL when empty.
  Statement& Bind(int index, std::optional<double> value);
  // Advances; true when a row is available, false when done.
  Result<bool> Step();
  // Step() until done (for statements without rows).
  Status Run();
  void Reset();

  int64_t ColumnInt(int index) const;
  double ColumnDouble(int index) const;
  std::string ColumnText(int index) const;
  // nullopt for NULL.
  std::optional<double> ColumnOptionalDouble(int index) const;

 private:
  friend class Database;
  Statement(sqlite3* db, sqlite3_stmt* stmt, WriteGate* gate)
      : db_(db), stmt_(stmt), gate_(gate) {}
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
  WriteGate* gate_ = nullptr;  // The connection's; outlives the statement.
  std::string bind_error_;
};

class Database {
 public:
  // Opens (creating if needed) the database file at 'path' (":memory:" for a
  // private in-memory one), in WAL mode with synchronous=FULL: an alarm the
  // station has accepted survives a power cut.
  //
  // An existing file that cannot be opened for writing (a disk remounted
  // read-only after errors, a file the station may not write, a full disk
  // that leaves no room for the WAL index) is opened read-only instead:
  // read_only() then says why, and every write fails as it would on a
  // failing disk, so the caller's degraded path (alarms shown, not stored,
  // robots' acknowledgements held) takes over. A read-only database whose
  // WAL index cannot be read either is opened as immutable: what the WAL
  // holds beyond the last checkpoint is not seen until a restart with a
  // writable disk.
  static Result<Database> Open(const std::string& path);

  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();  // Checkpoints the WAL and closes.

  Status Exec(
      std::string_view sql);  // For schema statements without parameters.
  Result<Statement> Prepare(std::string_view sql);
  Result<int64_t> UserVersion();
  // Why the database was opened read-only; empty when it takes writes.
  const std::string& read_only() const { return read_only_; }
  // How long a statement waits for a lock another connection holds
  // (default 5 s), and how long writes then fail at once (WriteGate; 0,
  // the default: never).
  void SetLockWaits(std::chrono::milliseconds busy_timeout,
                    std::chrono::milliseconds write_backoff);
  int64_t LastInsertRowId() const;
  // Rows changed by the last INSERT, UPDATE or DELETE.
  int64_t Changes() const;
  // Whether the last failed statement broke a UNIQUE or PRIMARY KEY constraint.
  bool LastErrorWasUniqueViolation() const;
  // Copies the WAL into the main file (for a clean shutdown or a backup).
  Status Checkpoint();
  const std::string& path() const { return path_; }

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  // Opens with 'flags' ('path' may be a file: URI with SQLITE_OPEN_URI) and
  // applies the station's pragmas ('writable': WAL and synchronous too). On
  // failure '*failed_code' (if given) is SQLite's primary result code.
  static Result<Database> OpenWith(const std::string& path, int flags,
                                   bool writable, int* failed_code);
  sqlite3* db_ = nullptr;
  std::string path_;
  std::string read_only_;
  // Heap-held so that statements keep pointing at it when the Database
  // moves.
  std::unique_ptr<WriteGate> gate_ = std::make_unique<WriteGate>();
};

// Begins in the constructor, rolls back in the destructor unless committed.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  const Status& begin_status() const { return begin_; }
  Status Commit();

 private:
  Database& db_;
  Status begin_;
  bool done_ = false;
};

}  // namespace canary::storage

#endif  // CANARY_STORAGE_SQLITE_DATABASE_H_
