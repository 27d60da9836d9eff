#include "common/time.h"

#include <gtest/gtest.h>

namespace canary {
namespace {

TEST(TimeTest, FormatsUtcWithMilliseconds) {
  EXPECT_EQ(FormatIso8601(FromUnixSeconds(0)), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(FormatIso8601(FromUnixSeconds(1797052180.25)),
            "2026-12-12T05:09:40.250Z");
}

TEST(TimeTest, ParseInvertsFormat) {
  const Time t = FromUnixSeconds(1797052180.125);
  auto back = ParseIso8601(FormatIso8601(t));
  ASSERT_TRUE(back.has_value());
  EXPECT_NEAR(ToUnixSeconds(*back), 1797052180.125, 1e-6);
}

TEST(TimeTest, ParseRejectsGarbage) {
  EXPECT_FALSE(ParseIso8601("yesterday").has_value());
  EXPECT_FALSE(ParseIso8601("2026-13-01T00:00:00Z").has_value());
  EXPECT_FALSE(ParseIso8601("2026-12-01T00:00:00").has_value());  // No zone.
  // Issue 26, defect 10: only the prefix was read.
  for (const char* bad :
       {"2026-12-01T00:00:00Zjunk", "2026-12-01T00:00:00.Z",
        " 2026-12-01T00:00:00Z", "+2026-12-01T00:00:00Z",
        "2026-12-01T00:00:4e1Z", "2026-12-01T00:00:00.1234567890Z",
        "2026-12-01 00:00:00Z", "2026-1-01T00:00:00Z"}) {
    EXPECT_FALSE(ParseIso8601(bad).has_value()) << bad;
  }
  EXPECT_TRUE(ParseIso8601("2026-12-01T00:00:00Z").has_value());
  EXPECT_TRUE(ParseIso8601("2026-12-01T00:00:00.5Z").has_value());
  EXPECT_TRUE(ParseIso8601("2026-12-01T00:00:00.123456789Z").has_value());
}

}  // namespace
}  // namespace canary
