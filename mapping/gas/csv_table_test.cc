#include "mapping/gas/csv_table.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

namespace canary::mapping {
namespace {

const std::vector<CsvColumn> kRig = {{{"signal", "raw"}, true},
                                     {{"reference", "concentration"}, true},
                                     {{"temperature_c"}, false}};

TEST(CsvTableTest, ReadsTheColumnsAskedForByAnyOfTheirNames) {
  std::istringstream in(
      "# rig export\n"
      "Time_s, RAW ,Concentration,operator\r\n"
      "0,0.41,0,anna\n"
      "\n"
      "10,7.42,100,anna\n"
      "20,+14.4,200,\"bo\"\n");
  const auto t = ReadCsvTable(in, kRig);
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->rows, 3u);
  EXPECT_TRUE(t->present[0]);
  EXPECT_FALSE(t->present[2]);
  EXPECT_DOUBLE_EQ(t->values[0][2], 14.4);
  EXPECT_DOUBLE_EQ(t->values[1][1], 100);
  EXPECT_TRUE(std::isnan(t->values[2][0]));
}

TEST(CsvTableTest, TimesMayBeIso8601) {
  std::istringstream in(
      "time,value\n2026-12-22T10:00:00Z,3.5\n1797933601.5,3.7\n");
  const auto t = ReadCsvTable(in, {{{"time", "t_s"}, true}, {{"value"}, true}});
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_DOUBLE_EQ(t->values[0][0], 1797933600);
  EXPECT_DOUBLE_EQ(t->values[0][1], 1797933601.5);
}

TEST(CsvTableTest, TheFirstBadLineFailsTheTableWithItsNumber) {
  auto error = [](const std::string& text) {
    std::istringstream in(text);
    const auto t = ReadCsvTable(in, kRig);
    return t ? std::string("ok") : t.error().code + ": " + t.error().message;
  };
  EXPECT_NE(error("signal,reference\n1,2\n1,x\n").find("line 3"),
            std::string::npos);
  EXPECT_NE(error("signal,reference\n1,2\n1,x\n").find("'x' in reference"),
            std::string::npos);
  EXPECT_NE(error("signal,reference\n1,2,3\n").find("line 2: 3 cells"),
            std::string::npos);
  EXPECT_NE(error("signal,reference\nnan,2\n").find("not a finite number"),
            std::string::npos);
  EXPECT_NE(error("signal,reference\n,2\n").find("empty"), std::string::npos);
  EXPECT_NE(error("voltage,reference\n1,2\n").find("no column named signal"),
            std::string::npos);
  EXPECT_NE(error("signal,reference\n").find("no rows"), std::string::npos);
  EXPECT_NE(error("").find("empty"), std::string::npos);
  std::istringstream many("signal,reference\n1,1\n2,2\n3,3\n");
  EXPECT_FALSE(ReadCsvTable(many, kRig, 2));
}

}  // namespace
}  // namespace canary::mapping
