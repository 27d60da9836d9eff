#include "server/auth/login_throttle.h"

#include <gtest/gtest.h>

#include <string>

namespace canary::server {
namespace {

const Time kT0 = FromUnixSeconds(1.8e9);

TEST(LoginThrottleTest, DelaysStartAfterTheFreeFailuresAndDoubleToTheCap) {
  const ThrottleTier tier{3, 10, 60};
  EXPECT_EQ(ThrottleDelayS(tier, 0), 0);
  EXPECT_EQ(ThrottleDelayS(tier, 2), 0);
  EXPECT_EQ(ThrottleDelayS(tier, 3), 10);
  EXPECT_EQ(ThrottleDelayS(tier, 4), 20);
  EXPECT_EQ(ThrottleDelayS(tier, 5), 40);
  EXPECT_EQ(ThrottleDelayS(tier, 6), 60);
  EXPECT_EQ(ThrottleDelayS(tier, 1000000), 60);
}

TEST(LoginThrottleTest, TiersAreKeptApartAndASuccessClearsOnlyItsPair) {
  LoginThrottleOptions o;
  o.account_at_address = {2, 10, 100};
  o.address = {3, 20, 100};
  o.account = {2, 5, 30};
  LoginThrottle throttle(o);
  throttle.Failed("ann", "10.0.0.1", false, kT0);
  EXPECT_EQ(throttle.Check("ann", "10.0.0.1", false, kT0).seconds, 0);
  throttle.Failed("ann", "10.0.0.1", false, kT0);
  auto w = throttle.Check("ann", "10.0.0.1", false, kT0);
  EXPECT_EQ(w.seconds, 10);
  EXPECT_EQ(w.tier, LoginThrottle::Tier::kAccountAtAddress);
  // Ann from elsewhere, and Bob from there, go ahead.
  EXPECT_EQ(throttle.Check("ann", "10.0.0.2", false, kT0).seconds, 0);
  EXPECT_EQ(throttle.Check("bob", "10.0.0.1", false, kT0).seconds, 0);
  // A third failure from there, for Bob, slows the address for everyone.
  throttle.Failed("bob", "10.0.0.1", false, kT0);
  w = throttle.Check("bob", "10.0.0.1", false, kT0);
  EXPECT_EQ(w.seconds, 20);
  EXPECT_EQ(w.tier, LoginThrottle::Tier::kAddress);
  EXPECT_EQ(throttle.DelayedUntil("ann", kT0), After(kT0, 10));
  // Ann's success from there clears her pair, not the address.
  throttle.Succeeded("ann", "10.0.0.1");
  EXPECT_EQ(throttle.DelayedUntil("ann", kT0), Time{});
  EXPECT_EQ(throttle.Check("ann", "10.0.0.1", false, kT0).seconds, 20);
  // Names without an account have an account tier here, so they look the
  // same as real ones.
  throttle.Failed("ghost", "10.0.0.3", true, kT0);
  throttle.Failed("ghost", "10.0.0.4", true, kT0);
  w = throttle.Check("ghost", "10.0.0.5", true, kT0);
  EXPECT_EQ(w.seconds, 5);
  EXPECT_EQ(w.tier, LoginThrottle::Tier::kAccount);
  throttle.Forget("ghost");
  EXPECT_EQ(throttle.Check("ghost", "10.0.0.5", true, kT0).seconds, 0);
}

TEST(LoginThrottleTest, MemoryIsBoundedAndIdleKeysAreForgotten) {
  LoginThrottleOptions o;
  o.max_keys = 100;
  o.forget_after_s = 60;
  LoginThrottle throttle(o);
  for (int i = 0; i < 1000; ++i)
    throttle.Failed("u" + std::to_string(i), "10.0.0.1", true, kT0);
  // The address's count kept growing (one key); names were capped.
  EXPECT_EQ(throttle.Check("x", "10.0.0.1", true, kT0).tier,
            LoginThrottle::Tier::kAddress);
  // An hour later the address's delay is over and its count starts again.
  const Time later = kT0 + std::chrono::hours(1);
  EXPECT_EQ(throttle.Check("x", "10.0.0.1", true, later).seconds, 0);
  throttle.Failed("x", "10.0.0.1", true, later);
  EXPECT_EQ(throttle.Check("x", "10.0.0.1", true, later).seconds, 0);
}

}  // namespace
}  // namespace canary::server
