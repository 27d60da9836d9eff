#include "mapping/gas/alarm_engine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace canary::mapping {
namespace {

GasThresholds Defaults(const std::string& gas) {
  for (const GasThresholds& t : DefaultGasThresholds()) {
    if (t.gas == gas) return t;
  }
  ADD_FAILURE() << "no defaults for " << gas;
  return {};
}

// "raised A1", "peak", "cleared A2", ... for each event.
std::vector<std::string> Names(const std::vector<AlarmEvent>& events) {
  std::vector<std::string> out;
  for (const AlarmEvent& e : events) {
    std::string s(AlarmEventTypeName(e.type));
    if (e.type != AlarmEvent::Type::kPeak) {
      s += " " + std::string(AlarmLevelName(e.level));
    }
    if (e.condition != AlarmCondition::kLevel) {
      s = std::string(AlarmConditionName(e.condition)) + " " + s;
    }
    out.push_back(s);
  }
  return out;
}

using Strings = std::vector<std::string>;

// Clearing at once, so each test's sequence shows the lifecycle plainly;
// the delay has its own test.
constexpr ExposureOptions kAtOnce{.clear_after_s = 0};

// Feeds 'values' one second apart at x = index; all the events.
std::vector<AlarmEvent> Feed(GasAlarmStream* stream,
                             const std::vector<double>& values, double* t_s) {
  std::vector<AlarmEvent> all;
  for (double v : values) {
    auto events = stream->Update(v, {*t_s, 0, 0}, *t_s);
    EXPECT_TRUE(events.has_value());
    if (events) all.insert(all.end(), events->begin(), events->end());
    *t_s += 1;
  }
  return all;
}

TEST(GasAlarmStreamTest,
     AnA1AlarmKeepsItsPeakAndClearsItselfPastTheHysteresis) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);  // A1 1.0, A2 1.5 %vol, 5 %.
  double t = 0;
  // 0.97 and 0.96 are within the hysteresis (clear below 0.95).
  const auto events = Feed(&ch4, {0.5, 1.0, 0.97, 1.2, 0.96, 0.94}, &t);
  EXPECT_EQ(Names(events), (Strings{"raised A1", "peak", "cleared A1"}));
  EXPECT_DOUBLE_EQ(events[0].threshold, 1.0);
  EXPECT_DOUBLE_EQ(events[1].value, 1.2);
  EXPECT_DOUBLE_EQ(events[1].where.x_m, 3);  // Where the peak was.
  EXPECT_FALSE(ch4.open(AlarmCondition::kLevel).has_value());
}

// With the default delay an alarm clears only after its gas has been gone
// 5 s: a sensor noisier than the hysteresis does not raise and clear in
// turn, and a latched alarm acknowledged right after the gas went clears
// with the next reading past the delay.
TEST(GasAlarmStreamTest, AnAlarmClearsOnlyOnceTheGasHasBeenGoneAWhile) {
  GasAlarmStream h2s(Defaults("H2S"));  // clear_after_s 5.
  double t = 0;
  std::vector<double> flapping;
  for (int i = 0; i < 20; ++i) flapping.push_back(i % 2 ? 8.0 : 12.0);
  EXPECT_EQ(Names(Feed(&h2s, flapping, &t)), (Strings{"raised A1"}));
  // The last 8 ppm came at 19 s; at 20-23 s the gas has been gone < 5 s.
  EXPECT_EQ(Names(Feed(&h2s, {1, 1, 1, 1}, &t)), Strings{});
  EXPECT_EQ(Names(Feed(&h2s, {1}, &t)), (Strings{"cleared A1"}));  // 24 s.

  EXPECT_EQ(Names(Feed(&h2s, {25, 1}, &t)), (Strings{"raised A2"}));
  auto acked = h2s.Acknowledge(AlarmCondition::kLevel, "op", t);
  ASSERT_TRUE(acked.has_value());
  EXPECT_EQ(Names(*acked), (Strings{"acknowledged A2"}));
  EXPECT_EQ(Names(Feed(&h2s, {1, 1, 1}, &t)), Strings{});
  EXPECT_EQ(Names(Feed(&h2s, {1, 1}, &t)), (Strings{"cleared A2"}));
}

TEST(GasAlarmStreamTest, AValueHoveringAtTheThresholdRaisesOneAlarm) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);
  std::vector<double> values;
  for (int i = 0; i < 100; ++i) values.push_back(i % 2 ? 1.01 : 0.99);
  double t = 0;
  const auto events = Feed(&ch4, values, &t);
  EXPECT_EQ(Names(events), (Strings{"raised A1"}));  // 1.01 is the peak.
  ASSERT_TRUE(ch4.open(AlarmCondition::kLevel).has_value());
  EXPECT_DOUBLE_EQ(ch4.open(AlarmCondition::kLevel)->peak_value, 1.01);
}

TEST(GasAlarmStreamTest, AnA2AlarmIsLatchedUntilAcknowledgedAndBack) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);
  double t = 0;
  EXPECT_EQ(Names(Feed(&ch4, {1.6, 0.5, 0.2}, &t)), (Strings{"raised A2"}));
  const auto& open = ch4.open(AlarmCondition::kLevel);
  ASSERT_TRUE(open.has_value());
  EXPECT_TRUE(open->latched);
  EXPECT_FALSE(open->condition_present);
  auto acked = ch4.Acknowledge(AlarmCondition::kLevel, "rescue-lead", t);
  ASSERT_TRUE(acked.has_value());
  EXPECT_EQ(Names(*acked), (Strings{"acknowledged A2", "cleared A2"}));
  EXPECT_EQ((*acked)[0].user, "rescue-lead");

  // The other order: acknowledged while the gas is still there, cleared
  // when it goes.
  EXPECT_EQ(Names(Feed(&ch4, {1.7}, &t)), (Strings{"raised A2"}));
  ASSERT_TRUE(ch4.Acknowledge(AlarmCondition::kLevel, "op", t).has_value());
  EXPECT_EQ(Names(Feed(&ch4, {1.45, 0.97}, &t)), Strings{});  // Still A1.
  EXPECT_EQ(Names(Feed(&ch4, {0.9}, &t)), (Strings{"cleared A2"}));
}

TEST(GasAlarmStreamTest, AnEscalationNeedsANewAcknowledgement) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);
  double t = 0;
  EXPECT_EQ(Names(Feed(&ch4, {1.1}, &t)), (Strings{"raised A1"}));
  ASSERT_TRUE(ch4.Acknowledge(AlarmCondition::kLevel, "op", t).has_value());
  EXPECT_EQ(Names(Feed(&ch4, {1.6, 0.3}, &t)), (Strings{"escalated A2"}));
  const auto& open = ch4.open(AlarmCondition::kLevel);
  ASSERT_TRUE(open.has_value());
  EXPECT_FALSE(open->acknowledged);  // Latched, not acknowledged: stays.
  EXPECT_DOUBLE_EQ(open->peak_value, 1.6);
  auto acked = ch4.Acknowledge(AlarmCondition::kLevel, "op", t);
  ASSERT_TRUE(acked.has_value());
  EXPECT_EQ(Names(*acked), (Strings{"acknowledged A2", "cleared A2"}));
}

TEST(GasAlarmStreamTest, IdlhIsTheTopLevel) {
  GasAlarmStream h2s(Defaults("H2S"), kAtOnce);  // 10 / 20 / IDLH 100 ppm.
  double t = 0;
  const auto events = Feed(&h2s, {5, 15, 120, 30}, &t);
  EXPECT_EQ(Names(events), (Strings{"raised A1", "escalated IDLH"}));
  EXPECT_DOUBLE_EQ(events[1].threshold, 100);
  EXPECT_DOUBLE_EQ(h2s.open(AlarmCondition::kLevel)->peak_value, 120);
}

TEST(GasAlarmStreamTest, OxygenDeficiencyAndEnrichmentAreTwoAlarms) {
  GasAlarmStream o2(Defaults("O2"),
                    kAtOnce);  // A1 below 19.5, A2 above 23.5, 1 %.
  double t = 0;
  auto events = Feed(&o2, {20.9, 19.0, 18.5, 19.6, 19.8}, &t);
  EXPECT_EQ(Names(events),
            (Strings{"o2_low raised A1", "o2_low peak", "o2_low cleared A1"}));
  EXPECT_DOUBLE_EQ(events[1].value, 18.5);  // Lower is worse.
  events = Feed(&o2, {24.0, 20.9}, &t);
  EXPECT_EQ(Names(events), (Strings{"o2_high raised A2"}));
  auto acked = o2.Acknowledge(AlarmCondition::kOxygenHigh, "op", t);
  ASSERT_TRUE(acked.has_value());
  EXPECT_EQ(Names(*acked),
            (Strings{"o2_high acknowledged A2", "o2_high cleared A2"}));
}

// TWA: the OSHA sum of concentration x time over 8 h, divided by 8 h.
TEST(GasAlarmStreamTest, TwaIsTheEightHourSumOverEightHours) {
  GasThresholds t = Defaults("H2S");  // TWA 10 ppm.
  GasAlarmStream h2s(t, kAtOnce);
  // 12 ppm every 10 s: the TWA grows by 12 ppm x t / 8 h and reaches 10 ppm
  // after 6 h 40 min.
  std::optional<double> raised_s;
  double time_s = 0;
  for (; time_s <= 7 * 3600; time_s += 10) {
    auto events = h2s.Update(12, {0, 0, 0}, time_s);
    ASSERT_TRUE(events.has_value());
    for (const AlarmEvent& e : *events) {
      if (e.condition == AlarmCondition::kTwa &&
          e.type == AlarmEvent::Type::kRaised) {
        raised_s = e.time_s;
        EXPECT_NEAR(e.value, 10, 0.01);
      }
    }
  }
  ASSERT_TRUE(raised_s.has_value());
  EXPECT_NEAR(*raised_s, 6 * 3600 + 40 * 60, 20);
  EXPECT_NEAR(h2s.twa(), 12.0 * 7 / 8, 0.01);
  // Then clean air for 2 h. At 9 h the window is the current minute (540)
  // and the 479 before it, so the gas of minutes 61-419 counts, and the
  // 10 s of minute 420 that the last 12 ppm reading held.
  for (; time_s <= 9 * 3600; time_s += 10) {
    ASSERT_TRUE(h2s.Update(0, {0, 0, 0}, time_s).has_value());
  }
  EXPECT_NEAR(h2s.twa(), 12.0 * (359 * 60 + 10) / (8 * 3600), 1e-9);
  // Latched: back below (8.98 < 9.5) but not acknowledged.
  ASSERT_TRUE(h2s.open(AlarmCondition::kTwa).has_value());
  auto acked = h2s.Acknowledge(AlarmCondition::kTwa, "op", time_s);
  ASSERT_TRUE(acked.has_value());
  EXPECT_EQ(Names(*acked), (Strings{"twa acknowledged A1", "twa cleared A1"}));
}

TEST(GasAlarmStreamTest, StelIsTheLastFifteenMinutesAndClearsItself) {
  GasAlarmStream h2s(Defaults("H2S"), kAtOnce);  // STEL 15 ppm.
  std::optional<double> raised_s, cleared_s;
  double time_s = 0;
  auto feed = [&](double value, double until_s) {
    for (; time_s < until_s; time_s += 5) {
      auto events = h2s.Update(value, {0, 0, 0}, time_s);
      ASSERT_TRUE(events.has_value());
      for (const AlarmEvent& e : *events) {
        if (e.condition != AlarmCondition::kStel) continue;
        if (e.type == AlarmEvent::Type::kRaised) raised_s = e.time_s;
        if (e.type == AlarmEvent::Type::kCleared) cleared_s = e.time_s;
      }
    }
  };
  // 20 ppm: 20 x t / 15 min reaches 15 ppm at 11 min 15 s.
  feed(20, 12 * 60);
  ASSERT_TRUE(raised_s.has_value());
  EXPECT_NEAR(*raised_s, 11 * 60 + 15, 10);
  EXPECT_NEAR(h2s.stel(), 20.0 * 12 / 15, 0.2);
  // Clean air: once the 12 gas minutes leave the 15-minute window enough
  // to be below 15 x 0.95 ppm, the STEL alarm is over by itself.
  feed(0, 40 * 60);
  ASSERT_TRUE(cleared_s.has_value());
  EXPECT_GT(*cleared_s, 15 * 60);
  EXPECT_LT(*cleared_s, 17 * 60);
  EXPECT_FALSE(h2s.open(AlarmCondition::kStel).has_value());
  EXPECT_NEAR(h2s.stel(), 0, 1e-12);
}

TEST(GasAlarmStreamTest, AGapInTheReadingsCountsAsNoExposure) {
  GasAlarmStream h2s(Defaults("H2S"), kAtOnce);
  ASSERT_TRUE(h2s.Update(100, {0, 0, 0}, 0).has_value());
  ASSERT_TRUE(h2s.Update(0, {0, 0, 0}, 3600).has_value());
  // The 100 ppm held for the 30 s max_hold_s, no longer.
  EXPECT_NEAR(h2s.twa(), 100.0 * 30 / (8 * 3600), 1e-9);
}

TEST(GasAlarmStreamTest, BadReadingsAreRefusedAndChangeNothing) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);
  ASSERT_TRUE(ch4.Update(1.2, {0, 0, 0}, 10).has_value());
  EXPECT_EQ(ch4.Update(std::nan(""), {0, 0, 0}, 11).error().code, "bad_value");
  EXPECT_EQ(ch4.Update(-0.1, {0, 0, 0}, 11).error().code, "bad_value");
  EXPECT_EQ(ch4.Update(0.1, {std::nan(""), 0, 0}, 11).error().code,
            "bad_reading");
  EXPECT_EQ(ch4.Update(0.1, {0, 0, 0}, 9).error().code, "out_of_order");
  EXPECT_EQ(ch4.level(), AlarmLevel::kA1);
  ASSERT_TRUE(ch4.open(AlarmCondition::kLevel).has_value());
  EXPECT_DOUBLE_EQ(ch4.open(AlarmCondition::kLevel)->peak_value, 1.2);
}

TEST(GasAlarmStreamTest, AcknowledgingNothingOrTwiceIsAnError) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);
  EXPECT_EQ(ch4.Acknowledge(AlarmCondition::kLevel, "op", 0).error().code,
            "not_found");
  ASSERT_TRUE(ch4.Update(2.0, {0, 0, 0}, 0).has_value());
  ASSERT_TRUE(ch4.Acknowledge(AlarmCondition::kLevel, "first", 1).has_value());
  auto again = ch4.Acknowledge(AlarmCondition::kLevel, "second", 2);
  ASSERT_FALSE(again.has_value());
  EXPECT_EQ(again.error().code, "already_acknowledged");
  EXPECT_NE(again.error().message.find("first"), std::string::npos);
  // CH4 has no exposure limits: no TWA or STEL alarm can exist.
  EXPECT_EQ(ch4.Acknowledge(AlarmCondition::kTwa, "op", 3).error().code,
            "not_found");
}

// A robot's own A1 warning (H2S 10 ppm): its peak follows the sensor,
// and it clears by itself 5 s after the gas has fallen 5 % below 10 ppm.
TEST(WarningWatchTest, AnA1WarningFollowsItsSensorAndClearsItself) {
  WarningWatch w(10, 12, /*lower_is_worse=*/false, /*latched=*/false);
  using C = WarningWatch::Change;
  EXPECT_FALSE(w.observed());
  EXPECT_EQ(w.Observe(15, 1), C::kNewPeak);
  EXPECT_EQ(w.peak_value(), 15);
  EXPECT_TRUE(w.observed());
  EXPECT_EQ(w.Observe(14, 2), C::kNone);
  EXPECT_EQ(w.Observe(9.8, 3), C::kNone);  // Within the hysteresis: still on.
  EXPECT_EQ(w.Observe(9, 4), C::kNone);    // Gone since 4 s...
  EXPECT_EQ(w.Observe(11, 6), C::kNone);   // ...back: the wait starts again.
  EXPECT_EQ(w.Observe(9, 7), C::kNone);
  EXPECT_EQ(w.Observe(9, 11.9), C::kNone);
  EXPECT_EQ(w.Observe(std::nan(""), 12.5), C::kNone);  // Ignored.
  EXPECT_EQ(w.Observe(9, 12), C::kCleared);            // 5 s gone.
  EXPECT_TRUE(w.cleared());
  EXPECT_EQ(w.Observe(30, 13), C::kNone);  // Over: a new warning is new.
  EXPECT_FALSE(w.Acknowledge());
}

TEST(WarningWatchTest, ALatchedWarningWaitsForTheOperatorAndTheGas) {
  using C = WarningWatch::Change;
  // Acknowledged while the gas is there: clears once it has gone.
  WarningWatch early(20, 25, false, true);
  EXPECT_FALSE(early.Acknowledge());
  EXPECT_EQ(early.Observe(5, 1), C::kNone);
  EXPECT_EQ(early.Observe(5, 6), C::kCleared);
  // Gas gone first: waits for the acknowledgement, which clears it.
  WarningWatch late(20, 25, false, true);
  EXPECT_EQ(late.Observe(5, 1), C::kNone);
  EXPECT_EQ(late.Observe(5, 10), C::kNone);
  EXPECT_FALSE(late.cleared());
  EXPECT_TRUE(late.Acknowledge());
  EXPECT_TRUE(late.cleared());
}

TEST(WarningWatchTest, OxygenDeficiencyIsWorseLower) {
  using C = WarningWatch::Change;
  WarningWatch o2(19.5, 19.0, /*lower_is_worse=*/true, false);
  EXPECT_EQ(o2.Observe(18.2, 1), C::kNewPeak);  // Lower is the peak.
  EXPECT_EQ(o2.peak_value(), 18.2);
  EXPECT_EQ(o2.Observe(20.2, 2), C::kNone);  // Under 19.5 x 1.05: still on.
  EXPECT_EQ(o2.Observe(20.6, 3), C::kNone);  // Gone since 3 s.
  EXPECT_EQ(o2.Observe(20.9, 8), C::kCleared);
}

// A reading the station could not place still counts: it raises the
// alarm, and where is unknown for that event and for the peak it makes.
TEST(GasAlarmStreamTest,
     AReadingOfUnknownPositionAlarmsWithItsPositionUnknown) {
  GasAlarmStream ch4(Defaults("CH4"), kAtOnce);
  AlarmPosition nowhere;
  nowhere.known = false;
  nowhere.x_m = NAN;  // Meaningless when unknown: not checked.
  auto raised = ch4.Update(1.1, nowhere, 1);
  ASSERT_TRUE(raised.has_value()) << raised.error().message;
  ASSERT_EQ(Names(*raised), (Strings{"raised A1"}));
  EXPECT_FALSE((*raised)[0].where.known);
  // A higher reading, placed: the peak moves to where it was.
  auto peak = ch4.Update(1.3, {4, 5, 0}, 2);
  ASSERT_TRUE(peak.has_value());
  ASSERT_EQ(Names(*peak), (Strings{"peak"}));
  EXPECT_TRUE(ch4.open(AlarmCondition::kLevel)->peak_where.known);
  EXPECT_EQ(ch4.open(AlarmCondition::kLevel)->peak_where.x_m, 4);
  // A higher one again, unplaced: the peak's place becomes unknown, not
  // the last known one.
  ASSERT_TRUE(ch4.Update(1.4, nowhere, 3).has_value());
  EXPECT_FALSE(ch4.open(AlarmCondition::kLevel)->peak_where.known);
  // A known position must still be finite.
  EXPECT_FALSE(ch4.Update(1.0, {NAN, 0, 0}, 4).has_value());
}

}  // namespace
}  // namespace canary::mapping
