#include "storage/account_store.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "storage/station_store.h"

namespace canary::storage {
namespace {

class AccountStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-accounts-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "station.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  static UserRecord User(const std::string& name, const std::string& role) {
    UserRecord u;
    u.name = name;
    u.role = role;
    u.password_hash = "$argon2id$v=19$m=65536,t=2,p=1$c2FsdA$aGFzaA";
    u.created = u.updated = FromUnixSeconds(1000);
    return u;
  }

  std::filesystem::path dir_;
  std::string path_;
};

TEST_F(AccountStoreTest, UsersRoundTripAndNamesAreUnique) {
  auto store = AccountStore::Open(path_);
  ASSERT_TRUE(store) << store.error().message;
  ASSERT_TRUE(store->InsertUser(User("alice", "admin")));
  ASSERT_TRUE(store->InsertUser(User("bob", "viewer")));
  auto again = store->InsertUser(User("alice", "viewer"));
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, "exists");

  auto bob = store->FindUser("bob");
  ASSERT_TRUE(bob && bob->has_value());
  UserRecord changed = **bob;
  changed.role = "operator";
  changed.failed_logins = 3;
  changed.locked_until = FromUnixSeconds(2000);
  changed.disabled = true;
  ASSERT_TRUE(store->UpdateUser(changed));
  bob = store->FindUser("bob");
  ASSERT_TRUE(bob && bob->has_value());
  EXPECT_EQ((*bob)->role, "operator");
  EXPECT_EQ((*bob)->failed_logins, 3);
  EXPECT_TRUE((*bob)->disabled);
  EXPECT_EQ(ToUnixSeconds((*bob)->locked_until), 2000);

  auto missing = store->UpdateUser(User("carol", "viewer"));
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, "not_found");
  auto all = store->ListUsers();
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].name, "alice");
}

TEST_F(AccountStoreTest, TheSchemaRefusesAnUnknownRole) {
  auto store = AccountStore::Open(path_);
  ASSERT_TRUE(store);
  EXPECT_FALSE(store->InsertUser(User("mallory", "root")));
}

TEST_F(AccountStoreTest, ExpiredSessionsAreDeletedOnLoad) {
  auto store = AccountStore::Open(path_);
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->InsertUser(User("alice", "admin")));
  SessionRecord live{
      "aa",       "alice", "csrf1", FromUnixSeconds(100), FromUnixSeconds(5000),
      "127.0.0.1"};
  SessionRecord old{
      "bb",       "alice", "csrf2", FromUnixSeconds(100), FromUnixSeconds(150),
      "127.0.0.1"};
  ASSERT_TRUE(store->InsertSession(live));
  ASSERT_TRUE(store->InsertSession(old));
  auto loaded = store->LoadSessions(FromUnixSeconds(1000));
  ASSERT_TRUE(loaded);
  ASSERT_EQ(loaded->size(), 1u);
  EXPECT_EQ((*loaded)[0].token_sha256, "aa");
  EXPECT_EQ((*loaded)[0].csrf_token, "csrf1");
  ASSERT_TRUE(store->DeleteSessionsOf("alice"));
  loaded = store->LoadSessions(FromUnixSeconds(1000));
  ASSERT_TRUE(loaded);
  EXPECT_TRUE(loaded->empty());
}

TEST_F(AccountStoreTest, AuditIsNewestFirstAndFiltersByAction) {
  auto store = AccountStore::Open(path_);
  ASSERT_TRUE(store);
  for (int i = 0; i < 5; ++i) {
    AuditRecord a;
    a.time = FromUnixSeconds(100 + i);
    a.actor = "alice";
    a.action = i % 2 == 0 ? "login" : "command";
    a.target = "ugv" + std::to_string(i);
    a.outcome = "ok";
    ASSERT_TRUE(store->InsertAudit(a));
  }
  auto logins = store->ListAudit("login", 10, 0);
  ASSERT_TRUE(logins);
  ASSERT_EQ(logins->size(), 3u);
  EXPECT_EQ((*logins)[0].target, "ugv4");
  EXPECT_EQ((*logins)[2].target, "ugv0");
  EXPECT_EQ(*store->CountAudit(""), 5);
  EXPECT_EQ(*store->CountAudit("command"), 2);
  AuditRecord bad;
  bad.actor = "x";
  bad.action = "login";
  bad.outcome = "maybe";
  EXPECT_FALSE(store->InsertAudit(bad));
}

TEST_F(AccountStoreTest, SharesTheFileWithTheStationStore) {
  auto station = StationStore::Open(path_);
  ASSERT_TRUE(station);
  auto accounts = AccountStore::Open(path_);
  ASSERT_TRUE(accounts) << accounts.error().message;
  ASSERT_TRUE(accounts->InsertUser(User("alice", "admin")));
  AlarmRecord a;
  a.robot = "ugv1";
  a.sensor_id = "s";
  a.gas = "CO";
  a.unit = "ppm";
  a.level = "A1";
  a.boot_id = "b";
  a.seq = 7;
  auto id = station->InsertAlarm(a);
  ASSERT_TRUE(id);
  ASSERT_TRUE(station->AcknowledgeAlarm(*id, "alice", FromUnixSeconds(50)));
  auto second = station->AcknowledgeAlarm(*id, "bob", FromUnixSeconds(60));
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, "already_acknowledged");
  auto found = station->FindAlarm(*id);
  ASSERT_TRUE(found && found->has_value());
  EXPECT_EQ((*found)->acked_by, "alice");
  EXPECT_EQ(ToUnixSeconds((*found)->acked), 50);
  auto none = station->AcknowledgeAlarm(*id + 100, "alice", FromUnixSeconds(1));
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "not_found");
}

}  // namespace
}  // namespace canary::storage
