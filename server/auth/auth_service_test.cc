#include "server/auth/auth_service.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "server/auth/password.h"

namespace canary::server {
namespace {

class AuthServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-auth-" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "station.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::shared_ptr<AuthService> Open(AuthOptions options = {}) {
    auto auth = AuthService::Open(path_, options, now_);
    EXPECT_TRUE(auth) << auth.error().message;
    return auth ? *auth : nullptr;
  }
  static std::string Cookie(const LoginResult& r) {
    return "theme=dark; " + std::string(kSessionCookie) + "=" + r.token;
  }

  std::filesystem::path dir_;
  std::string path_;
  Time now_ = FromUnixSeconds(1.8e9);
  const Actor cli_{"cli:test", ""};
};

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

TEST(CookieTest, FindsTheNamedCookieAmongOthers) {
  EXPECT_EQ(CookieValue("a=1; canary_session=abc ; b=2", "canary_session"),
            "abc");
  EXPECT_EQ(CookieValue("canary_session=", "canary_session"), "");
  EXPECT_FALSE(CookieValue("xcanary_session=abc", "canary_session"));
  EXPECT_FALSE(CookieValue("", "canary_session"));
  EXPECT_FALSE(CookieValue(";;;=;", "canary_session"));
}

TEST_F(AuthServiceTest, LoginOpensASessionThatSurvivesARestart) {
  auto auth = Open();
  ASSERT_TRUE(auth->CreateUser("alice", Role::kOperator, "alice password 1",
                               cli_, now_));
  const auto r = auth->Login("alice", "alice password 1", "10.0.0.5", now_);
  ASSERT_EQ(r.code, LoginResult::Code::kOk) << r.message;
  EXPECT_EQ(r.token.size(), 64u);
  const auto id = auth->Authenticate(Cookie(r), now_);
  ASSERT_TRUE(id);
  EXPECT_EQ(id->user, "alice");
  EXPECT_EQ(id->role, Role::kOperator);
  EXPECT_FALSE(id->csrf_token.empty());
  EXPECT_FALSE(
      auth->Authenticate("canary_session=" + std::string(64, 'a'), now_));
  const std::string cookie = auth->SessionCookieHeader(r.token);
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos);
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos);
  EXPECT_EQ(cookie.find("Secure"), std::string::npos);

  auth.reset();
  auto reopened = Open();
  const auto again = reopened->Authenticate(Cookie(r), now_);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->csrf_token, id->csrf_token);
  reopened->Logout(*again, "10.0.0.5", now_);
  EXPECT_FALSE(reopened->Authenticate(Cookie(r), now_));
  auto audit = reopened->ListAudit("", 10, 0);
  ASSERT_TRUE(audit);
  ASSERT_GE(audit->size(), 3u);
  EXPECT_EQ((*audit)[0].action, "logout");
  EXPECT_EQ((*audit)[1].action, "login");
  EXPECT_EQ((*audit)[1].outcome, "ok");
  EXPECT_EQ((*audit)[1].remote, "10.0.0.5");
}

TEST_F(AuthServiceTest, SessionsExpire) {
  AuthOptions options;
  options.session_ttl_s = 60;
  options.secure_cookies = true;
  auto auth = Open(options);
  ASSERT_TRUE(
      auth->CreateUser("bob", Role::kViewer, "bob's password", cli_, now_));
  const auto r = auth->Login("bob", "bob's password", "127.0.0.1", now_);
  ASSERT_EQ(r.code, LoginResult::Code::kOk);
  EXPECT_TRUE(auth->Authenticate(Cookie(r), FromUnixSeconds(1.8e9 + 59)));
  EXPECT_FALSE(auth->Authenticate(Cookie(r), FromUnixSeconds(1.8e9 + 61)));
  EXPECT_NE(auth->SessionCookieHeader(r.token).find("; Secure"),
            std::string::npos);
}

TEST_F(AuthServiceTest,
       WrongPasswordsLockTheAccountAndUnknownNamesLookTheSame) {
  AuthOptions options;
  options.max_failures_per_account = 3;
  options.lockout_s = 600;
  options.max_failures_per_address = 100;
  auto auth = Open(options);
  ASSERT_TRUE(
      auth->CreateUser("carol", Role::kAdmin, "carol's password", cli_, now_));
  for (int i = 0; i < 3; ++i) {
    const auto r =
        auth->Login("carol", "guess " + std::to_string(i), "10.0.0.9", now_);
    EXPECT_EQ(r.code, LoginResult::Code::kInvalid);
    EXPECT_EQ(r.message, "invalid name or password");
    const auto u = auth->Login("nobody", "guess", "10.0.0.9", now_);
    EXPECT_EQ(u.code, LoginResult::Code::kInvalid);
    EXPECT_EQ(u.message, r.message);
  }
  // Locked now, even with the right password; so is the unknown name.
  auto locked = auth->Login("carol", "carol's password", "10.0.0.9", now_);
  EXPECT_EQ(locked.code, LoginResult::Code::kLocked);
  EXPECT_NEAR(locked.retry_after_s, 600, 1);
  EXPECT_EQ(auth->Login("nobody", "x", "10.0.0.9", now_).code,
            LoginResult::Code::kLocked);
  // After the lock-out the right password works.
  const Time later = FromUnixSeconds(1.8e9 + 601);
  EXPECT_EQ(auth->Login("carol", "carol's password", "10.0.0.9", later).code,
            LoginResult::Code::kOk);
  EXPECT_EQ(auth->login_failures(), 6u);
  EXPECT_EQ(auth->logins_refused(), 2u);
  auto failed = auth->ListAudit("login", 100, 0);
  ASSERT_TRUE(failed);
  int locked_entries = 0;
  for (const auto& a : *failed)
    locked_entries += a.detail.find("account locked") != std::string::npos;
  // The failure that locked carol, then the refusals for carol and nobody.
  EXPECT_EQ(locked_entries, 3);
}

TEST_F(AuthServiceTest, AnAddressWithTooManyFailuresIsRefused) {
  AuthOptions options;
  options.max_failures_per_account = 100;
  options.max_failures_per_address = 4;
  options.address_window_s = 300;
  auto auth = Open(options);
  ASSERT_TRUE(
      auth->CreateUser("dave", Role::kViewer, "dave's password", cli_, now_));
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(
        auth->Login("user" + std::to_string(i), "x", "10.1.1.1", now_).code,
        LoginResult::Code::kInvalid);
  }
  const auto refused = auth->Login("dave", "dave's password", "10.1.1.1", now_);
  EXPECT_EQ(refused.code, LoginResult::Code::kRateLimited);
  EXPECT_GT(refused.retry_after_s, 0);
  // Another address is not affected; the first is again after the window.
  EXPECT_EQ(auth->Login("dave", "dave's password", "10.1.1.2", now_).code,
            LoginResult::Code::kOk);
  EXPECT_EQ(auth->Login("dave", "dave's password", "10.1.1.1",
                        FromUnixSeconds(1.8e9 + 301))
                .code,
            LoginResult::Code::kOk);
}

TEST_F(AuthServiceTest, ChangesEndSessionsAndTheLastAdminStays) {
  auto auth = Open();
  ASSERT_TRUE(
      auth->CreateUser("erin", Role::kAdmin, "erin's password", cli_, now_));
  ASSERT_TRUE(
      auth->CreateUser("frank", Role::kOperator, "frank password", cli_, now_));
  EXPECT_EQ(
      auth->CreateUser("frank", Role::kViewer, "another password", cli_, now_)
          .error()
          .code,
      "exists");
  EXPECT_EQ(
      auth->CreateUser("bad name", Role::kViewer, "long password", cli_, now_)
          .error()
          .code,
      "bad_name");
  EXPECT_EQ(
      auth->CreateUser("gina", Role::kViewer, "short", cli_, now_).error().code,
      "weak_password");

  const auto r = auth->Login("frank", "frank password", "127.0.0.1", now_);
  ASSERT_EQ(r.code, LoginResult::Code::kOk);
  // Setting the role it already has changes nothing and ends nothing.
  UserChange same;
  same.role = Role::kOperator;
  ASSERT_TRUE(auth->ChangeUser("frank", same, {"erin", ""}, now_));
  EXPECT_TRUE(auth->Authenticate(Cookie(r), now_));
  UserChange demote;
  demote.role = Role::kViewer;
  ASSERT_TRUE(auth->ChangeUser("frank", demote, {"erin", ""}, now_));
  EXPECT_FALSE(auth->Authenticate(Cookie(r), now_));
  const auto r2 = auth->Login("frank", "frank password", "127.0.0.1", now_);
  ASSERT_EQ(r2.code, LoginResult::Code::kOk);
  EXPECT_EQ(auth->Authenticate(Cookie(r2), now_)->role, Role::kViewer);

  UserChange disable;
  disable.disabled = true;
  ASSERT_TRUE(auth->ChangeUser("frank", disable, {"erin", ""}, now_));
  EXPECT_FALSE(auth->Authenticate(Cookie(r2), now_));
  EXPECT_EQ(auth->Login("frank", "frank password", "127.0.0.1", now_).code,
            LoginResult::Code::kInvalid);

  const auto last = auth->ChangeUser("erin", demote, {"erin", ""}, now_);
  ASSERT_FALSE(last);
  EXPECT_EQ(last.error().code, "last_admin");
  EXPECT_EQ(auth->ChangeUser("nobody", demote, {"erin", ""}, now_).error().code,
            "not_found");
}

TEST_F(AuthServiceTest, AnEndedSessionIsToldApartFromAnExpiredOne) {
  AuthOptions options;
  options.session_ttl_s = 60;
  auto auth = Open(options);
  ASSERT_TRUE(
      auth->CreateUser("ida", Role::kOperator, "ida's password", cli_, now_));
  const auto a = auth->Login("ida", "ida's password", "127.0.0.1", now_);
  const auto b = auth->Login("ida", "ida's password", "127.0.0.2", now_);
  ASSERT_EQ(a.code, LoginResult::Code::kOk);
  ASSERT_EQ(b.code, LoginResult::Code::kOk);
  EXPECT_FALSE(auth->SessionEnded(Cookie(a)));
  // Expiry and logout are not an ending by an account change.
  EXPECT_FALSE(auth->Authenticate(Cookie(a), FromUnixSeconds(1.8e9 + 61)));
  EXPECT_FALSE(auth->SessionEnded(Cookie(a)));
  auth->Logout(*auth->Authenticate(Cookie(b), now_), "127.0.0.2", now_);
  EXPECT_FALSE(auth->SessionEnded(Cookie(b)));
  EXPECT_FALSE(auth->SessionEnded(""));
  EXPECT_FALSE(auth->SessionEnded("canary_session=not-a-token"));
  // The user's password changed elsewhere: the other session ended, this
  // one goes on.
  const auto c = auth->Login("ida", "ida's password", "127.0.0.1", now_);
  const auto d = auth->Login("ida", "ida's password", "127.0.0.2", now_);
  ASSERT_TRUE(auth->ChangeOwnPassword(*auth->Authenticate(Cookie(c), now_),
                                      "ida's password", "ida's new password",
                                      "127.0.0.1", now_));
  EXPECT_FALSE(auth->SessionEnded(Cookie(c)));
  EXPECT_TRUE(auth->SessionEnded(Cookie(d)));
  // Disabled by an admin: ended.
  UserChange disable;
  disable.disabled = true;
  ASSERT_TRUE(auth->ChangeUser("ida", disable, {"cli:test", ""}, now_));
  EXPECT_FALSE(auth->Authenticate(Cookie(c), now_));
  EXPECT_TRUE(auth->SessionEnded(Cookie(c)));
}

TEST_F(AuthServiceTest, ChangingOwnPasswordNeedsTheCurrentOne) {
  auto auth = Open();
  ASSERT_TRUE(
      auth->CreateUser("hank", Role::kViewer, "hank's password", cli_, now_));
  const auto a = auth->Login("hank", "hank's password", "127.0.0.1", now_);
  const auto b = auth->Login("hank", "hank's password", "127.0.0.2", now_);
  ASSERT_EQ(a.code, LoginResult::Code::kOk);
  const auto me = auth->Authenticate(Cookie(a), now_);
  ASSERT_TRUE(me);
  EXPECT_EQ(auth->ChangeOwnPassword(*me, "wrong one!", "hank's new password",
                                    "127.0.0.1", now_)
                .error()
                .code,
            "invalid");
  ASSERT_TRUE(auth->ChangeOwnPassword(
      *me, "hank's password", "hank's new password", "127.0.0.1", now_));
  EXPECT_TRUE(auth->Authenticate(Cookie(a), now_));   // This session stays.
  EXPECT_FALSE(auth->Authenticate(Cookie(b), now_));  // The other ended.
  EXPECT_EQ(auth->Login("hank", "hank's password", "127.0.0.1", now_).code,
            LoginResult::Code::kInvalid);
  EXPECT_EQ(auth->Login("hank", "hank's new password", "127.0.0.1", now_).code,
            LoginResult::Code::kOk);
}

}  // namespace
}  // namespace canary::server
