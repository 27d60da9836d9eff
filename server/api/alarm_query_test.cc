#include "server/api/alarm_query.h"

#include <gtest/gtest.h>

#include "common/time.h"

namespace canary::server {
namespace {

TEST(AlarmQueryTest, AnEmptyQueryIsTheFirstPageOfEverything) {
  auto q = ParseAlarmQuery("");
  ASSERT_TRUE(q.has_value());
  EXPECT_EQ(q->limit, 50);
  EXPECT_EQ(q->offset, 0);
  EXPECT_FALSE(q->from || q->to || q->acknowledged || q->box);
  EXPECT_TRUE(q->gas.empty() && q->level.empty() && q->robot.empty());
}

TEST(AlarmQueryTest, ReadsEveryFilter) {
  auto q = ParseAlarmQuery(
      "limit=20&offset=40&from=2026-12-20T08%3A00%3A00Z&to=2026-12-20T09:00:"
      "00.5Z&gas=H2S&level=IDLH&robot=ugv-1&source=robot&state=unacknowledged&"
      "bbox=-10.5,0,20,1e2");
  ASSERT_TRUE(q.has_value()) << q.error().message;
  EXPECT_EQ(q->limit, 20);
  EXPECT_EQ(q->offset, 40);
  EXPECT_EQ(FormatIso8601(*q->from), "2026-12-20T08:00:00.000Z");
  EXPECT_EQ(FormatIso8601(*q->to), "2026-12-20T09:00:00.500Z");
  EXPECT_EQ(q->gas, "H2S");
  EXPECT_EQ(q->level, "IDLH");
  EXPECT_EQ(q->robot, "ugv-1");
  EXPECT_EQ(q->source, "robot");
  ASSERT_TRUE(q->acknowledged.has_value());
  EXPECT_FALSE(*q->acknowledged);
  ASSERT_TRUE(q->box.has_value());
  EXPECT_DOUBLE_EQ(q->box->min_x_m, -10.5);
  EXPECT_DOUBLE_EQ(q->box->max_y_m, 100);
}

TEST(AlarmQueryTest, AMalformedFilterIsAnErrorThatNamesIt) {
  struct Case {
    const char* query;
    const char* code;
    const char* names;
  };
  for (const Case& c : {
           Case{"limit=0", "bad_parameter", "limit"},
           Case{"limit=1001", "bad_parameter", "limit"},
           Case{"offset=-1", "bad_parameter", "offset"},
           Case{"from=yesterday", "bad_parameter", "from"},
           Case{"from=2026-12-20T09:00:00Z&to=2026-12-20T08:00:00Z",
                "bad_parameter", "to"},
           Case{"level=A3", "bad_parameter", "level"},
           Case{"gas=H2S;DROP", "bad_parameter", "gas"},
           Case{"robot=", "bad_parameter", "robot"},
           Case{"source=sky", "bad_parameter", "source"},
           Case{"state=open", "bad_parameter", "state"},
           Case{"bbox=1,2,3", "bad_parameter", "bbox"},
           Case{"bbox=1,2,3,nan", "bad_parameter", "bbox"},
           Case{"bbox=5,0,1,1", "bad_parameter", "bbox"},
           Case{"gas=H2S&gas=CO", "bad_parameter", "gas"},
           Case{"gas=%4", "bad_parameter", "escape"},
           Case{"lvl=A1", "unknown_parameter", "lvl"},
       }) {
    auto q = ParseAlarmQuery(c.query);
    ASSERT_FALSE(q.has_value()) << c.query;
    EXPECT_EQ(q.error().code, c.code) << c.query;
    EXPECT_NE(q.error().message.find(c.names), std::string::npos)
        << c.query << ": " << q.error().message;
  }
}

}  // namespace
}  // namespace canary::server
