#include "storage/sqlite/database.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>

namespace canary::storage {
namespace {

namespace fs = std::filesystem;

// Runs 'check' in a child whose writes to files fail (RLIMIT_FSIZE 0, as on
// a full or read-only disk, for a test running as root too); its exit code.
template <class F>
int InAChildThatCannotWrite(F check) {
  const pid_t pid = fork();
  if (pid == 0) {
    signal(SIGXFSZ, SIG_IGN);
    const rlimit none{0, RLIM_INFINITY};
    setrlimit(RLIMIT_FSIZE, &none);
    _exit(check());
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100;
}

// A fresh directory with the database's path in it.
class DatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/canary-db-XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
    path_ = (dir_ / "station.db").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string path_;
};

// Issue 26, defect 8: such a database stopped the station at start-up.
TEST_F(DatabaseTest, AnExistingDatabaseThatCannotBeWrittenOpensReadOnly) {
  {
    auto db = Database::Open(path_);
    ASSERT_TRUE(db) << db.error().message;
    EXPECT_EQ(db->read_only(), "");
    ASSERT_TRUE(
        db->Exec("CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (7)"));
  }
  const int code = InAChildThatCannotWrite([&] {
    auto db = Database::Open(path_);
    if (!db) return 1;
    if (db->read_only().empty()) return 2;
    auto read = db->Prepare("SELECT x FROM t");
    if (!read || !read->Step() || read->ColumnInt(0) != 7) return 3;
    if (db->Exec("INSERT INTO t VALUES (8)")) return 4;  // Writes fail.
    return 0;
  });
  EXPECT_EQ(code, 0);
}

TEST_F(DatabaseTest, WritesPauseWhileAnotherConnectionHoldsTheLock) {
  auto a = Database::Open(path_);
  auto b = Database::Open(path_);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->Exec("CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1)"));
  a->SetLockWaits(std::chrono::milliseconds(10), std::chrono::hours(1));
  ASSERT_TRUE(b->Exec("BEGIN EXCLUSIVE"));
  auto insert = [&] {
    auto stmt = a->Prepare("INSERT INTO t VALUES (2)");
    return stmt ? stmt->Run() : Status(Unexpected{stmt.error()});
  };
  // The first write finds the lock taken (SQLite's own error)...
  auto first = insert();
  ASSERT_FALSE(first);
  EXPECT_EQ(first.error().code, "sqlite_error");
  // ...later ones fail at once, without waiting, until the backoff ends.
  auto second = insert();
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, "busy");
  EXPECT_FALSE(a->Exec("BEGIN IMMEDIATE"));
  // Reads go on.
  auto read = a->Prepare("SELECT count(*) FROM t");
  ASSERT_TRUE(read);
  auto row = read->Step();
  ASSERT_TRUE(row && *row);
  EXPECT_EQ(read->ColumnInt(0), 1);
  ASSERT_TRUE(b->Exec("COMMIT"));
  // Without a backoff, the next write tries again, and works.
  a->SetLockWaits(std::chrono::milliseconds(10), std::chrono::milliseconds(0));
  EXPECT_TRUE(insert());
}

}  // namespace
}  // namespace canary::storage
