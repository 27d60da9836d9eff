#include "mapping/gas/gas_alarm_rules.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::mapping {
namespace {

GasThresholds ThresholdsFor(const std::string& gas) {
  for (const auto& t : DefaultGasThresholds()) {
    if (t.gas == gas) return t;
  }
  ADD_FAILURE() << "no default for " << gas;
  return {};
}

TEST(GasAlarmRulesTest, DefaultsMatchDetectorPractice) {
  const auto ch4 = ThresholdsFor("CH4");
  EXPECT_EQ(ch4.unit, "%vol");
  EXPECT_DOUBLE_EQ(ch4.a1, 1.0);
  EXPECT_DOUBLE_EQ(ch4.a2, 1.5);
  const auto h2s = ThresholdsFor("H2S");
  EXPECT_DOUBLE_EQ(h2s.a1, 10);
  EXPECT_DOUBLE_EQ(h2s.a2, 20);
  EXPECT_DOUBLE_EQ(*h2s.idlh, 100);
  EXPECT_TRUE(ThresholdsFor("O2").oxygen);
}

TEST(GasAlarmRulesTest, RisingGasClimbsLevelsAndRaisesEach) {
  GasAlarmTracker t(ThresholdsFor("H2S"));
  EXPECT_FALSE(t.Update(5).has_value());
  auto a1 = t.Update(12);
  ASSERT_TRUE(a1.has_value());
  EXPECT_TRUE(a1->raised);
  EXPECT_EQ(a1->to, AlarmLevel::kA1);
  EXPECT_DOUBLE_EQ(a1->threshold, 10);
  auto a2 = t.Update(25);
  ASSERT_TRUE(a2.has_value());
  EXPECT_EQ(a2->to, AlarmLevel::kA2);
  auto idlh = t.Update(150);
  ASSERT_TRUE(idlh.has_value());
  EXPECT_EQ(idlh->to, AlarmLevel::kIdlh);
}

TEST(GasAlarmRulesTest, JumpStraightToA2) {
  GasAlarmTracker t(ThresholdsFor("CH4"));
  auto tr = t.Update(2.0);
  ASSERT_TRUE(tr.has_value());
  EXPECT_EQ(tr->from, AlarmLevel::kNone);
  EXPECT_EQ(tr->to, AlarmLevel::kA2);
}

TEST(GasAlarmRulesTest, HysteresisStopsChatter) {
  GasAlarmTracker t(ThresholdsFor("H2S"));  // A1 at 10 ppm, 5 % hysteresis.
  ASSERT_TRUE(t.Update(10.1).has_value());
  int transitions = 0;
  for (double v : {9.9, 10.05, 9.8, 10.2, 9.6, 10.0})
    transitions += t.Update(v).has_value();
  EXPECT_EQ(transitions, 0);
  EXPECT_EQ(t.level(), AlarmLevel::kA1);
  auto cleared = t.Update(9.4);  // Below 9.5: clears.
  ASSERT_TRUE(cleared.has_value());
  EXPECT_FALSE(cleared->raised);
  EXPECT_EQ(t.level(), AlarmLevel::kNone);
}

TEST(GasAlarmRulesTest, OxygenDeficiencyAlarmsWhenFalling) {
  GasAlarmTracker t(ThresholdsFor("O2"));
  EXPECT_FALSE(t.Update(20.9).has_value());
  auto low = t.Update(19.0);
  ASSERT_TRUE(low.has_value());
  EXPECT_EQ(low->to, AlarmLevel::kA1);
  EXPECT_FALSE(t.Update(19.6).has_value());  // Within hysteresis.
  EXPECT_TRUE(t.Update(20.5).has_value());   // Recovered.
  auto high = t.Update(24.0);
  ASSERT_TRUE(high.has_value());
  EXPECT_EQ(high->to, AlarmLevel::kA2);
}

TEST(GasAlarmRulesTest, OxygenFromEnrichedToDeficientIsANewAlarm) {
  GasAlarmTracker t(ThresholdsFor("O2"));
  auto high = t.Update(24.0);
  ASSERT_TRUE(high.has_value());
  EXPECT_TRUE(high->raised);
  auto low = t.Update(18.0);  // Straight from A2 (enriched) to A1 (deficient).
  ASSERT_TRUE(low.has_value());
  EXPECT_EQ(low->to, AlarmLevel::kA1);
  EXPECT_TRUE(low->raised);
  auto ok = t.Update(20.9);
  ASSERT_TRUE(ok.has_value());
  EXPECT_FALSE(ok->raised);
}

TEST(GasAlarmRulesTest, ConvertsLowerExplosiveLimitForFlammables) {
  EXPECT_DOUBLE_EQ(*ConvertGasConcentration("CH4", 20, "%LEL", "%vol"), 1.0);
  EXPECT_DOUBLE_EQ(*ConvertGasConcentration("CH4", 1.5, "%vol", "%LEL"), 30.0);
  EXPECT_DOUBLE_EQ(*ConvertGasConcentration("CH4", 10, "%LEL", "ppm"), 5000.0);
  EXPECT_DOUBLE_EQ(*ConvertGasConcentration("H2S", 10, "ppm", "ppm"), 10.0);
  EXPECT_FALSE(ConvertGasConcentration("H2S", 10, "%LEL", "ppm").has_value());
}

TEST(GasAlarmRulesTest, NonFiniteValuesAreIgnored) {
  GasAlarmTracker t(ThresholdsFor("CO"));
  EXPECT_FALSE(t.Update(std::nan("")).has_value());
  EXPECT_FALSE(t.Update(INFINITY).has_value());
  EXPECT_EQ(t.level(), AlarmLevel::kNone);
}

TEST(GasAlarmRulesTest, ConvertsConcentrationUnits) {
  EXPECT_DOUBLE_EQ(*ConvertConcentration(1.0, "%vol", "ppm"), 10000.0);
  EXPECT_DOUBLE_EQ(*ConvertConcentration(500, "ppm", "%vol"), 0.05);
  EXPECT_DOUBLE_EQ(*ConvertConcentration(2500, "ppb", "ppm"), 2.5);
  EXPECT_FALSE(ConvertConcentration(1, "furlong", "ppm").has_value());
  EXPECT_EQ(ConvertConcentration(1, "ppm", "%LEL").error().code,
            "unknown_unit");
}

TEST(GasAlarmRulesTest, LevelNamesRoundTrip) {
  for (auto l : {AlarmLevel::kNone, AlarmLevel::kA1, AlarmLevel::kA2,
                 AlarmLevel::kIdlh}) {
    EXPECT_EQ(ParseAlarmLevel(AlarmLevelName(l)), l);
  }
  EXPECT_FALSE(ParseAlarmLevel("A3").has_value());
}

}  // namespace
}  // namespace canary::mapping
