#include "server/auth/password.h"

#include <gtest/gtest.h>

#include <string>

namespace canary::server {
namespace {

TEST(PasswordTest, HashesVerifyAndDiffer) {
  auto a = HashPassword("correct horse battery");
  auto b = HashPassword("correct horse battery");
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->rfind("$argon2id$", 0), 0u) << *a;
  EXPECT_NE(*a, *b);  // Salted.
  EXPECT_TRUE(VerifyPassword(*a, "correct horse battery"));
  EXPECT_FALSE(VerifyPassword(*a, "correct horse battery!"));
  EXPECT_FALSE(VerifyPassword("not a hash", "x"));
  EXPECT_FALSE(VerifyPassword(DummyPasswordHash(), ""));
}

TEST(PasswordTest, PolicyRefusesShortLongAndControlCharacters) {
  EXPECT_FALSE(CheckPasswordPolicy("short"));
  EXPECT_FALSE(CheckPasswordPolicy(std::string(200, 'x')));
  EXPECT_FALSE(CheckPasswordPolicy("long enough\npassword"));
  EXPECT_TRUE(CheckPasswordPolicy("long enough password"));
}

// Issue 26, defect 6: the policy checked length only.
TEST(PasswordTest, TheListsDebianShipsAreLoaded) {
  const PasswordLists& lists = LoadedPasswordLists();
  EXPECT_TRUE(lists.missing.empty())
      << "run scripts/setup: " << lists.missing.front();
  EXPECT_GT(lists.entries, 50000u);
}

TEST(PasswordTest, CommonRepeatedSequentialAndNamedPasswordsAreRefused) {
  for (const char* weak : {
           "aaaaaaaaaa",
           "1234567890",
           "password12",
           "Password!23",
           "P@ssw0rd2024",
           "qwertyuiop",
           "0987654321",
           "abcdefghijk",
           "abcabcabcabc",
           "12121212121",
           "zyxwvutsrqp",
           "!!sunshine!!",
           "Dragon123456",
           "m0nk3y12345",
           "canary2026!",
           "canarycanary",
           "1111111111",
           "7777777777",
       }) {
    const auto s = CheckPasswordPolicy(weak);
    EXPECT_FALSE(s) << weak;
    if (!s) {
      EXPECT_EQ(s.error().code, "weak_password");
    }
  }
  // The account's own name, repeated, reversed, or most of the password.
  for (const char* named :
       {"hannelore1", "HanneloreHannelore", "erolennah12", "hannelore!!!"}) {
    EXPECT_FALSE(CheckPasswordPolicy(named, {"hannelore"})) << named;
  }
}

TEST(PasswordTest, PassphrasesAndRandomStringsAreAccepted) {
  for (const char* good : {
           "correct horse battery staple",
           "a long enough secret",
           "shaft 3 gas check",
           "Tr0ub4dor&3-xkcd",
           "q8#Lm2v!Zp7w",
           "nina-password-2",
           "vic password 1",
           "8305719264",
           "hannelore's lamp at the portal",
           "83057192a64",
           "9#4!x2@7&1q",
       }) {
    const auto s = CheckPasswordPolicy(good, {"hannelore"});
    EXPECT_TRUE(s) << good << ": " << (s ? "" : s.error().message);
  }
}

}  // namespace
}  // namespace canary::server
