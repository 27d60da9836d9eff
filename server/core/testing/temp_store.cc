#include "server/core/testing/temp_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

namespace canary::server::testing {
namespace {

void Exec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << sql << ": " << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

}  // namespace

TempStore::TempStore() {
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  dir_ = std::filesystem::temp_directory_path() /
         ("canary_" + std::string(test ? test->test_suite_name() : "test") +
          "_" + (test ? test->name() : "") + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir_);
  std::filesystem::create_directories(dir_);
  path_ = (dir_ / "station.db").string();
  auto store = storage::StationStore::Open(path_);
  EXPECT_TRUE(store.has_value()) << store.error().message;
  if (store) store_.emplace(std::move(*store));
}

TempStore::~TempStore() {
  store_.reset();
  std::error_code ignored;
  std::filesystem::remove_all(dir_, ignored);
}

void TempStore::Refuse(const std::string& table, const std::string& message) {
  for (const char* when : {"INSERT", "UPDATE"}) {
    Exec(path_, "CREATE TRIGGER refuse_" + table + "_" + when + " BEFORE " +
                    when + " ON " + table + " BEGIN SELECT RAISE(FAIL, '" +
                    message + "'); END");
  }
}

void TempStore::Allow(const std::string& table) {
  for (const char* when : {"INSERT", "UPDATE"}) {
    Exec(path_, "DROP TRIGGER IF EXISTS refuse_" + table + "_" + when);
  }
}

}  // namespace canary::server::testing
