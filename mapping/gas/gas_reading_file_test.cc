#include "mapping/gas/gas_reading_file.h"

#include <gtest/gtest.h>

#include <sstream>

namespace canary::mapping {
namespace {

Result<GasReadingFile> Read(const std::string& text,
                            const char* columns = nullptr) {
  std::istringstream in(text);
  if (columns == nullptr) return ReadGasReadings(in);
  auto c = ParseGasReadingColumns(columns);
  EXPECT_TRUE(c.has_value());
  return ReadGasReadings(in, &*c);
}

TEST(GasReadingFileTest, ThreeFieldsAreXYValueAndTimeIsTheIndex) {
  auto f = Read("# x y co2\n1 2 500\n\n  3.5\t-4 480.5\r\n");
  ASSERT_TRUE(f.has_value()) << f.error().message;
  ASSERT_EQ(f->readings.size(), 2u);
  EXPECT_FALSE(f->has_time);
  EXPECT_TRUE(f->z_m.empty());
  EXPECT_DOUBLE_EQ(f->readings[1].x_m, 3.5);
  EXPECT_DOUBLE_EQ(f->readings[1].y_m, -4);
  EXPECT_DOUBLE_EQ(f->readings[1].value, 480.5);
  EXPECT_DOUBLE_EQ(f->readings[1].time_s, 1);
}

TEST(GasReadingFileTest, FiveFieldsCarryZAndTime) {
  auto f = Read("1 2 0.5 10 100.25\n");
  ASSERT_TRUE(f.has_value());
  EXPECT_TRUE(f->has_time);
  ASSERT_EQ(f->z_m.size(), 1u);
  EXPECT_DOUBLE_EQ(f->z_m[0], 0.5);
  EXPECT_DOUBLE_EQ(f->readings[0].value, 10);
  EXPECT_DOUBLE_EQ(f->readings[0].time_s, 100.25);
  auto g = Read("1 2 10 7\n", "xyvt");
  ASSERT_TRUE(g.has_value());
  EXPECT_DOUBLE_EQ(g->readings[0].time_s, 7);
}

TEST(GasReadingFileTest, TheFirstBadLineIsNamed) {
  struct Case {
    const char* text;
    const char* columns;
    const char* says;
  };
  for (const Case& c : {
           Case{"1 2 3\n1 2\n", nullptr, "line 2: 2 fields"},
           Case{"# x y ? ?\n\n1 2 3 4\n", nullptr, "line 3: 4 fields could be"},
           Case{"1 2 3\n\n1 2 3 4\n", nullptr, "line 3: 4 fields where"},
           Case{"1 2 3\n1 2 3 4\n", "xyv", "line 2: 4 fields where"},
           Case{"1 2 abc\n", nullptr, "line 1: field 3 is not a number"},
           Case{"1 2 3x\n", nullptr, "line 1: field 3 is not a number"},
           Case{"1 nan 3\n", nullptr, "line 1: field 2 is not finite"},
           Case{"1 2 1e999\n", nullptr, "line 1: field 3 is not finite"},
           Case{"1 2 3\n1 2 -0.5\n", nullptr, "line 2: negative concentration"},
           Case{"# only a comment\n", nullptr, "no readings"},
       }) {
    auto f = Read(c.text, c.columns);
    ASSERT_FALSE(f.has_value()) << c.text;
    EXPECT_NE(f.error().message.find(c.says), std::string::npos)
        << f.error().message;
  }
  EXPECT_FALSE(ParseGasReadingColumns("xy").has_value());
}

}  // namespace
}  // namespace canary::mapping
