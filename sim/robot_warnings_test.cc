#include "sim/robot_warnings.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace canary::sim {
namespace {

WarningReading Reading(std::string gas, std::string unit, double value,
                       std::string sensor_id = "gas-1") {
  return WarningReading{.sensor_id = std::move(sensor_id),
                        .gas = std::move(gas),
                        .unit = std::move(unit),
                        .value = value,
                        .x_m = 12.0,
                        .y_m = 4.5,
                        .z_m = -1.0};
}

// The levels warned for a sequence of values of one gas, "" for none.
std::vector<std::string> Levels(RobotWarnings* warnings, const std::string& gas,
                                const std::string& unit,
                                const std::vector<double>& values) {
  std::vector<std::string> out;
  for (double v : values) {
    const std::optional<RobotWarning> w = warnings->Feed(Reading(gas, unit, v));
    out.push_back(w ? w->level : "");
  }
  return out;
}

using Levels_t = std::vector<std::string>;

TEST(RobotWarningsTest, DefaultsAreTheMinePractice) {
  RobotWarnings warnings;
  const std::vector<WarningThresholds> t = warnings.thresholds();
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].gas, "CH4");
  EXPECT_EQ(t[0].unit, "%vol");
  EXPECT_EQ(t[0].a1, 1.0);
  EXPECT_EQ(t[0].a2, 1.5);
  EXPECT_FALSE(t[0].idlh.has_value());
  EXPECT_EQ(t[1].gas, "H2S");
  EXPECT_EQ(t[1].a1, 10);
  EXPECT_EQ(t[1].a2, 20);
  EXPECT_EQ(t[1].idlh, 100);
  EXPECT_FALSE(t[1].oxygen);
  EXPECT_EQ(t[2].gas, "O2");
  EXPECT_TRUE(t[2].oxygen);
  EXPECT_EQ(t[2].a1, 19.5);
  EXPECT_EQ(t[2].a2, 23.5);
}

TEST(RobotWarningsTest, WarnsOnceWhenALevelIsCrossedWithTheReadingAndPlace) {
  RobotWarnings warnings;
  EXPECT_FALSE(warnings.Feed(Reading("CH4", "%vol", 0.5)));
  const std::optional<RobotWarning> w =
      warnings.Feed(Reading("CH4", "%vol", 1.1, "gas-CH4"));
  ASSERT_TRUE(w.has_value());
  EXPECT_EQ(w->sensor_id, "gas-CH4");
  EXPECT_EQ(w->gas, "CH4");
  EXPECT_EQ(w->value, 1.1);
  EXPECT_EQ(w->unit, "%vol");
  EXPECT_EQ(w->level, "A1");
  EXPECT_EQ(w->threshold, 1.0);
  EXPECT_EQ(w->x_m, 12.0);
  EXPECT_EQ(w->y_m, 4.5);
  EXPECT_EQ(w->z_m, -1.0);
  // Staying above: no more warnings.
  EXPECT_FALSE(warnings.Feed(Reading("CH4", "%vol", 1.2, "gas-CH4")));
  EXPECT_FALSE(warnings.Feed(Reading("CH4", "%vol", 1.05, "gas-CH4")));
  // Another sensor of the same gas has its own state.
  EXPECT_TRUE(warnings.Feed(Reading("CH4", "%vol", 1.1, "gas-CH4-b")));
}

TEST(RobotWarningsTest, JumpsWarnTheMostSevereLevelAndEscalationWarnsAgain) {
  RobotWarnings warnings;
  // 0 -> 25 ppm crosses A1 and A2 at once: one A2 warning.
  EXPECT_EQ(Levels(&warnings, "H2S", "ppm", {0, 25, 30, 120, 150}),
            (Levels_t{"", "A2", "", "IDLH", ""}));
  RobotWarnings other;
  EXPECT_EQ(Levels(&other, "H2S", "ppm", {5, 12, 15, 22}),
            (Levels_t{"", "A1", "", "A2"}));
  const std::optional<RobotWarning> w = other.Feed(Reading("H2S", "ppm", 101));
  ASSERT_TRUE(w);
  EXPECT_EQ(w->level, "IDLH");
  EXPECT_EQ(w->threshold, 100);
}

TEST(RobotWarningsTest, HysteresisTenPercentBelowTheThreshold) {
  RobotWarnings warnings;
  // A1 at 1.0 %vol clears below 0.9: dipping to 0.95 and back is one
  // warning; falling to 0.85 and back is two.
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {1.0, 0.95, 1.0, 0.92, 1.3}),
            (Levels_t{"A1", "", "", "", ""}));
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {0.85, 1.01}),
            (Levels_t{"", "A1"}));
  // Down from A2 (1.5) to 1.4: A2 still held (clears below 1.35).
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {1.6, 1.4, 1.6}),
            (Levels_t{"A2", "", ""}));
  // Below 1.35 it drops to A1 (no warning); above 1.5 again warns A2.
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {1.3, 1.55}),
            (Levels_t{"", "A2"}));
}

TEST(RobotWarningsTest, OxygenWarnsOnDeficiencyAndOnEnrichment) {
  RobotWarnings warnings;
  EXPECT_EQ(Levels(&warnings, "O2", "%vol", {20.9, 19.6, 19.4, 19.0, 19.7}),
            (Levels_t{"", "", "A1", "", ""}));
  // Deficiency clears above 19.5 * 1.02 = 19.89.
  EXPECT_EQ(Levels(&warnings, "O2", "%vol", {20.9, 19.5}),
            (Levels_t{"", "A1"}));
  const std::optional<RobotWarning> low =
      warnings.Feed(Reading("O2", "%vol", 20.5));
  EXPECT_FALSE(low);
  const std::optional<RobotWarning> high =
      warnings.Feed(Reading("O2", "%vol", 24.0));
  ASSERT_TRUE(high);
  EXPECT_EQ(high->level, "A2");
  EXPECT_EQ(high->threshold, 23.5);
  // Straight from enrichment to deficiency: a different hazard, warned.
  const std::optional<RobotWarning> dropped =
      warnings.Feed(Reading("O2", "%vol", 18.0));
  ASSERT_TRUE(dropped);
  EXPECT_EQ(dropped->level, "A1");
  EXPECT_EQ(dropped->threshold, 19.5);
}

TEST(RobotWarningsTest, UnknownGasesUnitsAndNonFiniteValuesAreIgnored) {
  RobotWarnings warnings;
  EXPECT_FALSE(warnings.Feed(Reading("CO", "ppm", 5000)));
  EXPECT_FALSE(warnings.Feed(Reading("CH4", "furlongs", 50)));
  EXPECT_FALSE(warnings.Feed(
      Reading("CH4", "%vol", std::numeric_limits<double>::quiet_NaN())));
  EXPECT_FALSE(warnings.Feed(
      Reading("CH4", "%vol", std::numeric_limits<double>::infinity())));
  // A convertible unit is compared in the thresholds' unit and reported in
  // the reading's: 31 %LEL of CH4 is 1.55 %vol (A2); A2 is 30 %LEL.
  const std::optional<RobotWarning> w =
      warnings.Feed(Reading("CH4", "%LEL", 31));
  ASSERT_TRUE(w);
  EXPECT_EQ(w->level, "A2");
  EXPECT_EQ(w->unit, "%LEL");
  EXPECT_NEAR(w->threshold, 30, 1e-9);
  const std::optional<RobotWarning> ppm =
      warnings.Feed(Reading("CH4", "ppm", 11000, "other"));
  ASSERT_TRUE(ppm);
  EXPECT_EQ(ppm->level, "A1");
  EXPECT_NEAR(ppm->threshold, 10000, 1e-6);
}

TEST(RobotWarningsTest, SetThresholdsReplacesTheNamedGases) {
  RobotWarnings warnings;
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {0.6}), (Levels_t{""}));
  ASSERT_TRUE(warnings.SetThresholds(
      {MakeWarningThresholds("CH4", "%vol", 0.5, 1.0),
       MakeWarningThresholds("CO", "ppm", 35, 70, 1200)}));
  // The CH4 state starts afresh under the new thresholds.
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {0.6, 1.2}),
            (Levels_t{"A1", "A2"}));
  EXPECT_EQ(Levels(&warnings, "CO", "ppm", {40, 1300}),
            (Levels_t{"A1", "IDLH"}));
  // H2S kept its defaults.
  EXPECT_EQ(Levels(&warnings, "H2S", "ppm", {15}), (Levels_t{"A1"}));
  EXPECT_EQ(warnings.thresholds().size(), 4u);
  const WarningThresholds o2 = MakeWarningThresholds("O2", "%vol", 19.0, 23.0);
  EXPECT_TRUE(o2.oxygen);
  EXPECT_EQ(o2.hysteresis_fraction, kOxygenHysteresisFraction);
  EXPECT_TRUE(warnings.SetThresholds({o2}));
  EXPECT_EQ(Levels(&warnings, "O2", "%vol", {19.2, 18.9}),
            (Levels_t{"", "A1"}));
}

TEST(RobotWarningsTest, InvalidThresholdsAreRejectedAndChangeNothing) {
  RobotWarnings warnings;
  const auto error = [&](std::vector<WarningThresholds> t) {
    const Status s = warnings.SetThresholds(t);
    if (s) return std::string("accepted");
    EXPECT_EQ(s.error().code, "bad_thresholds");
    return s.error().message;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NE(error({}).find("1 to 16"), std::string::npos);
  EXPECT_NE(error(std::vector<WarningThresholds>(
                      17, MakeWarningThresholds("CO", "ppm", 1, 2)))
                .find("1 to 16"),
            std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "%vol", 1.5, 1.0)}).find("below a2"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "%vol", 1.0, 1.0)}).find("below a2"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("O2", "%vol", 23.5, 19.5)}).find("below a2"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "%vol", nan, 1.0)}).find("finite"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "%vol", 1.0, inf)}).find("finite"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "%vol", -1.0, 1.0)}).find("positive"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "%vol", 0.0, 1.0)}).find("positive"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("H2S", "ppm", 10, 20, 15)}).find("above a2"),
      std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("H2S", "ppm", 10, 20, nan)}).find("idlh"),
      std::string::npos);
  EXPECT_NE(error({MakeWarningThresholds("O2", "%vol", 19.5, 23.5, 30)})
                .find("no idlh"),
            std::string::npos);
  EXPECT_NE(error({MakeWarningThresholds("CH4", "%vol", 50, 150)})
                .find("at most 100"),
            std::string::npos);
  EXPECT_NE(error({MakeWarningThresholds("H2S", "%LEL", 1, 2)}).find("%LEL"),
            std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("CH4", "mg/m3", 1, 2)}).find("unknown unit"),
      std::string::npos);
  EXPECT_NE(error({MakeWarningThresholds("", "ppm", 1, 2)}).find("gas name"),
            std::string::npos);
  EXPECT_NE(
      error({MakeWarningThresholds("C H4", "ppm", 1, 2)}).find("gas name"),
      std::string::npos);
  WarningThresholds rising_o2 = MakeWarningThresholds("O2", "%vol", 19.5, 23.5);
  rising_o2.oxygen = false;
  EXPECT_NE(error({rising_o2}).find("oxygen"), std::string::npos);
  WarningThresholds falling_co = MakeWarningThresholds("CO", "ppm", 35, 70);
  falling_co.oxygen = true;
  EXPECT_NE(error({falling_co}).find("only O2"), std::string::npos);
  EXPECT_NE(error({MakeWarningThresholds("CO", "ppm", 35, 70),
                   MakeWarningThresholds("CO", "ppm", 30, 60)})
                .find("twice"),
            std::string::npos);
  // All or nothing: a good entry next to a bad one is not applied.
  EXPECT_NE(error({MakeWarningThresholds("CH4", "%vol", 0.2, 0.4),
                   MakeWarningThresholds("H2S", "ppm", 20, 10)}),
            "accepted");
  const std::vector<WarningThresholds> t = warnings.thresholds();
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].gas, "CH4");
  EXPECT_EQ(t[0].a1, 1.0);
  EXPECT_EQ(Levels(&warnings, "CH4", "%vol", {0.5}), (Levels_t{""}));
}

}  // namespace
}  // namespace canary::sim
