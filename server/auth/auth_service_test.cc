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

// Issue 26, defect 7: five wrong passwords locked an operator out for 15
// minutes, from everywhere, surviving a restart. Now a guesser's address
// waits longer and longer; the operator elsewhere logs in.
TEST_F(AuthServiceTest, AGuesserIsSlowedButTheOperatorElsewhereLogsIn) {
  auto auth = Open();
  ASSERT_TRUE(
      auth->CreateUser("carol", Role::kAdmin, "carol's password", cli_, now_));
  Time t = now_;
  for (int i = 0; i < 5; ++i) {
    const auto r =
        auth->Login("carol", "guess " + std::to_string(i), "10.0.0.9", t);
    EXPECT_EQ(r.code, LoginResult::Code::kInvalid);
    EXPECT_EQ(r.message, "invalid name or password");
    const auto u = auth->Login("nobody", "guess", "10.0.0.9", t);
    EXPECT_EQ(u.code, LoginResult::Code::kInvalid);
    EXPECT_EQ(u.message, r.message);
  }
  // From the guesser's address: a wait, even with the right password, and
  // the same for the unknown name.
  auto slowed = auth->Login("carol", "carol's password", "10.0.0.9", t);
  EXPECT_EQ(slowed.code, LoginResult::Code::kLocked);
  EXPECT_NEAR(slowed.retry_after_s, 30, 1);
  const auto unknown = auth->Login("nobody", "x", "10.0.0.9", t);
  EXPECT_EQ(unknown.code, LoginResult::Code::kLocked);
  EXPECT_NEAR(unknown.retry_after_s, 30, 1);
  // The operator at the command post is not held up.
  EXPECT_EQ(auth->Login("carol", "carol's password", "10.0.0.20", t).code,
            LoginResult::Code::kOk);
  // Each further wrong guess from there doubles the wait, up to 15 min.
  std::vector<double> waits;
  for (int i = 0; i < 8; ++i) {
    t += std::chrono::seconds(901);
    EXPECT_EQ(auth->Login("carol", "guess", "10.0.0.9", t).code,
              LoginResult::Code::kInvalid);
    waits.push_back(auth->Login("carol", "guess", "10.0.0.9", t).retry_after_s);
  }
  EXPECT_EQ(waits,
            (std::vector<double>{60, 120, 240, 480, 900, 900, 900, 900}));
  // A restart does not lock carol out: the account-wide delay is short.
  auth.reset();
  auth = Open();
  EXPECT_EQ(auth->Login("carol", "carol's password", "10.0.0.21", t).code,
            LoginResult::Code::kOk);
  EXPECT_EQ(auth->logins_refused(), 0u);  // This instance's.
}

TEST_F(AuthServiceTest, ManyAddressesGuessingOneAccountWaitAMinuteAtMost) {
  auto auth = Open();
  ASSERT_TRUE(
      auth->CreateUser("erin", Role::kOperator, "erin's password", cli_, now_));
  Time t = now_;
  // A botnet: each address tries twice (never slowed per address).
  for (int i = 0; i < 40; ++i) {
    const std::string from = "10.9." + std::to_string(i / 2) + ".1";
    const auto r = auth->Login("erin", "guess", from, t);
    if (r.code == LoginResult::Code::kLocked) {
      EXPECT_LE(r.retry_after_s, 60) << i;
      t += std::chrono::seconds(static_cast<int>(r.retry_after_s));
      continue;
    }
    EXPECT_EQ(r.code, LoginResult::Code::kInvalid) << i;
  }
  // The account as a whole is slowed now, by at most a minute, and an
  // admin sees it.
  const auto wait = auth->Login("erin", "erin's password", "10.0.0.20", t);
  EXPECT_EQ(wait.code, LoginResult::Code::kLocked);
  EXPECT_GT(wait.retry_after_s, 0);
  EXPECT_LE(wait.retry_after_s, 60);
  auto users = auth->ListUsers(t);
  ASSERT_TRUE(users);
  ASSERT_EQ(users->size(), 1u);
  EXPECT_GT((*users)[0].locked_until, t);
  // The admin's override: at once.
  UserChange unlock;
  unlock.unlock = true;
  ASSERT_TRUE(auth->ChangeUser("erin", unlock, cli_, t));
  EXPECT_EQ(auth->Login("erin", "erin's password", "10.0.0.20", t).code,
            LoginResult::Code::kOk);
}

TEST_F(AuthServiceTest, AnAddressSprayingManyAccountsIsSlowed) {
  auto auth = Open();
  ASSERT_TRUE(
      auth->CreateUser("dave", Role::kViewer, "dave's password", cli_, now_));
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(
        auth->Login("user" + std::to_string(i), "x", "10.1.1.1", now_).code,
        LoginResult::Code::kInvalid);
  }
  const auto refused = auth->Login("dave", "dave's password", "10.1.1.1", now_);
  EXPECT_EQ(refused.code, LoginResult::Code::kRateLimited);
  EXPECT_NEAR(refused.retry_after_s, 30, 1);
  // Another address is not affected; the first is again after the wait.
  EXPECT_EQ(auth->Login("dave", "dave's password", "10.1.1.2", now_).code,
            LoginResult::Code::kOk);
  EXPECT_EQ(auth->Login("dave", "dave's password", "10.1.1.1",
                        now_ + std::chrono::seconds(31))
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

// Issue 26, defect 5: twelve wrong 'current' passwords through a stolen
// session went unchecked, a way around the login's delays.
TEST_F(AuthServiceTest, WrongCurrentPasswordsCountAsFailedLogins) {
  auto auth = Open();
  ASSERT_TRUE(
      auth->CreateUser("ivan", Role::kViewer, "ivan's password", cli_, now_));
  const auto a = auth->Login("ivan", "ivan's password", "10.2.2.2", now_);
  ASSERT_EQ(a.code, LoginResult::Code::kOk);
  const auto me = auth->Authenticate(Cookie(a), now_);
  ASSERT_TRUE(me);
  int invalid = 0, limited = 0;
  double retry = 0;
  for (int i = 0; i < 12; ++i) {
    const auto s =
        auth->ChangeOwnPassword(*me, "guess " + std::to_string(i),
                                "a brand new secret", "10.2.2.2", now_, &retry);
    ASSERT_FALSE(s);
    invalid += s.error().code == "invalid";
    limited += s.error().code == "rate_limited";
  }
  EXPECT_EQ(invalid, 5);
  EXPECT_EQ(limited, 7);
  EXPECT_NEAR(retry, 30, 1);
  // Even the right current password waits, and so does a login from there.
  EXPECT_EQ(auth->ChangeOwnPassword(*me, "ivan's password",
                                    "a brand new secret", "10.2.2.2", now_)
                .error()
                .code,
            "rate_limited");
  EXPECT_EQ(auth->Login("ivan", "ivan's password", "10.2.2.2", now_).code,
            LoginResult::Code::kLocked);
  const auto audit = auth->ListAudit("password", 100, 0);
  ASSERT_TRUE(audit);
  EXPECT_EQ(audit->size(), 13u);
}

}  // namespace
}  // namespace canary::server
