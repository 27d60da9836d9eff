#include "sim/gas_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/scenario.h"

namespace canary::sim {
namespace {

// Alarm thresholds the station is expected to use for the mine.
constexpr double kCh4AlarmPercent = 1.0;
constexpr double kH2sAlarmPpm = 10.0;

const GasSource& SourceOf(const Scenario& s, const std::string& gas) {
  for (const GasSource& source : s.gas_sources) {
    if (source.gas == gas) return source;
  }
  ADD_FAILURE() << "no source of " << gas;
  return s.gas_sources.front();
}

double At(const GasField& field, const std::string& gas, double x, double y,
          double t) {
  const std::optional<double> c = field.Concentration(gas, x, y, t);
  EXPECT_TRUE(c.has_value()) << gas;
  return c.value_or(NAN);
}

TEST(GasFieldTest, KnowsTheScenarioGasesAndUnits) {
  const GasField field(MineScenario());
  ASSERT_EQ(field.species().size(), 3u);
  EXPECT_EQ(field.species()[0].gas, "O2");
  EXPECT_EQ(field.species()[0].unit, "%vol");
  EXPECT_EQ(field.species()[1].gas, "CH4");
  EXPECT_EQ(field.species()[2].gas, "H2S");
  EXPECT_EQ(field.species()[2].unit, "ppm");
  EXPECT_FALSE(field.Concentration("CO", 0, 0, 0).has_value());
}

TEST(GasFieldTest, BackgroundFarFromSources) {
  const GasField field(MineScenario());
  EXPECT_NEAR(At(field, "CH4", -10, 15.5, 0), 0.05, 1e-6);
  EXPECT_NEAR(At(field, "H2S", -10, 15.5, 0), 0.0, 1e-6);
  EXPECT_NEAR(At(field, "O2", -10, 15.5, 0), 20.9, 1e-6);
}

TEST(GasFieldTest, AboveAlarmAtTheSourcesAtAllTimes) {
  const Scenario mine = MineScenario();
  const GasField field(mine);
  const GasSource& ch4 = SourceOf(mine, "CH4");
  const GasSource& h2s = SourceOf(mine, "H2S");
  for (double t : {0.0, 17.0, 45.0, 90.0, 333.0}) {
    EXPECT_NEAR(At(field, "CH4", ch4.x_m, ch4.y_m, t), 3.05, 1e-9);
    EXPECT_NEAR(At(field, "H2S", h2s.x_m, h2s.y_m, t), 40.0, 1e-9);
    // Within 1.5 m of the source in any direction: still in alarm.
    for (double a = 0; a < 2 * std::numbers::pi; a += 0.5) {
      EXPECT_GT(At(field, "CH4", ch4.x_m + 1.5 * std::cos(a),
                   ch4.y_m + 1.5 * std::sin(a), t),
                kCh4AlarmPercent);
      EXPECT_GT(At(field, "H2S", h2s.x_m + 1.5 * std::cos(a),
                   h2s.y_m + 1.5 * std::sin(a), t),
                kH2sAlarmPpm);
    }
  }
}

TEST(GasFieldTest, WellBelowAlarmTenMetresAway) {
  const Scenario mine = MineScenario();
  const GasField field(mine);
  ASSERT_EQ(mine.ventilation.direction_rad, 0.0);  // Downwind is +x.
  for (double t : {0.0, 30.0, 60.0, 90.0}) {
    for (const std::string gas : {"CH4", "H2S"}) {
      const GasSource& s = SourceOf(mine, gas);
      const double alarm = gas == "CH4" ? kCh4AlarmPercent : kH2sAlarmPpm;
      // Crosswind and upwind: a fifth of the alarm level at most.
      EXPECT_LT(At(field, gas, s.x_m, s.y_m + 10, t), 0.2 * alarm) << gas;
      EXPECT_LT(At(field, gas, s.x_m, s.y_m - 10, t), 0.2 * alarm) << gas;
      EXPECT_LT(At(field, gas, s.x_m - 10, s.y_m, t), 0.2 * alarm) << gas;
      // Downwind the plume reaches further, but is below half the alarm.
      EXPECT_LT(At(field, gas, s.x_m + 10, s.y_m, t), 0.5 * alarm) << gas;
    }
  }
}

TEST(GasFieldTest, AlarmRegionsAreCompact) {
  const Scenario mine = MineScenario();
  const GasField field(mine);
  const GasSource& ch4 = SourceOf(mine, "CH4");
  const GasSource& h2s = SourceOf(mine, "H2S");
  for (double t : {0.0, 40.0, 80.0}) {
    int ch4_cells = 0, h2s_cells = 0;
    for (double x = mine.bounds.min_x_m; x <= mine.bounds.max_x_m; x += 0.25) {
      for (double y = mine.bounds.min_y_m; y <= mine.bounds.max_y_m;
           y += 0.25) {
        if (At(field, "CH4", x, y, t) > kCh4AlarmPercent) {
          ++ch4_cells;
          EXPECT_LT(std::hypot(x - ch4.x_m, y - ch4.y_m), 6.0) << x << "," << y;
        }
        if (At(field, "H2S", x, y, t) > kH2sAlarmPpm) {
          ++h2s_cells;
          EXPECT_LT(std::hypot(x - h2s.x_m, y - h2s.y_m), 6.0) << x << "," << y;
        }
      }
    }
    // Not a pin prick either: several square metres (16 cells per m^2).
    EXPECT_GT(ch4_cells, 10 * 16);
    EXPECT_GT(h2s_cells, 10 * 16);
  }
}

TEST(GasFieldTest, PlumeIsLongerDownwindThanUpwindOrCrosswind) {
  const Scenario mine = MineScenario();
  const GasField field(mine);
  const GasSource& s = SourceOf(mine, "CH4");
  for (double r : {2.0, 4.0, 6.0}) {
    const double down = At(field, "CH4", s.x_m + r, s.y_m, 0);
    EXPECT_GT(down, At(field, "CH4", s.x_m - r, s.y_m, 0)) << r;
    EXPECT_GT(down, At(field, "CH4", s.x_m, s.y_m + r, 0)) << r;
    EXPECT_GT(down, At(field, "CH4", s.x_m, s.y_m - r, 0)) << r;
  }
  // Decays monotonically along the centreline both ways.
  double previous = At(field, "CH4", s.x_m, s.y_m, 0);
  for (double d = 0.5; d <= 12; d += 0.5) {
    const double c = At(field, "CH4", s.x_m + d, s.y_m, 0);
    EXPECT_LT(c, previous) << d;
    previous = c;
  }
}

TEST(GasFieldTest, PlumeMeandersSlowlyAndSmoothly) {
  const Scenario mine = MineScenario();
  const GasField field(mine);
  const GasSource& s = SourceOf(mine, "CH4");
  // A point off the axis downwind sees the plume swing past.
  const double x = s.x_m + 6, y = s.y_m + 1.5;
  double lo = 1e9, hi = -1e9, previous = At(field, "CH4", x, y, 0);
  for (double t = 0.1; t <= 120; t += 0.1) {
    const double c = At(field, "CH4", x, y, t);
    lo = std::min(lo, c);
    hi = std::max(hi, c);
    EXPECT_LT(std::abs(c - previous), 0.01) << t;  // Smooth in time.
    previous = c;
  }
  EXPECT_GT(hi - lo, 0.05);  // But it does move.
  // Periodic with the meander period.
  EXPECT_NEAR(At(field, "CH4", x, y, 7), At(field, "CH4", x, y, 127), 1e-9);
}

TEST(GasFieldTest, MethaneDisplacesOxygen) {
  const Scenario mine = MineScenario();
  const GasField field(mine);
  const GasSource& s = SourceOf(mine, "CH4");
  for (double dx : {0.0, 2.0, 4.0}) {
    const double ch4 = At(field, "CH4", s.x_m + dx, s.y_m, 0);
    const double o2 = At(field, "O2", s.x_m + dx, s.y_m, 0);
    // (The H2S far away displaces a few ppm more.)
    EXPECT_NEAR(o2, 20.9 * (1 - (ch4 - 0.05) / 100), 1e-5) << dx;
  }
  EXPECT_NEAR(At(field, "O2", s.x_m, s.y_m, 0), 20.273, 1e-3);
}

TEST(GasFieldTest, StillAirGivesIsotropicPlumes) {
  Scenario still = MineScenario();
  still.ventilation.speed_mps = 0;
  const GasField field(still);
  const GasSource& s = SourceOf(still, "H2S");
  const double east = At(field, "H2S", s.x_m + 3, s.y_m, 5);
  EXPECT_NEAR(east, At(field, "H2S", s.x_m - 3, s.y_m, 5), 1e-9);
  EXPECT_NEAR(east, At(field, "H2S", s.x_m, s.y_m + 3, 5), 1e-9);
  EXPECT_NEAR(east, 40 * std::exp(-3 / s.plume.upwind_decay_m), 1e-9);
}

TEST(GasFieldTest, PlumeFollowsTheVentilationDirection) {
  Scenario north = MineScenario();
  north.ventilation.direction_rad = std::numbers::pi / 2;
  for (GasSource& s : north.gas_sources) s.plume.meander_amplitude_rad = 0;
  const GasField field(north);
  const GasSource& s = SourceOf(north, "CH4");
  EXPECT_GT(At(field, "CH4", s.x_m, s.y_m + 4, 0),
            At(field, "CH4", s.x_m + 4, s.y_m, 0));
  EXPECT_NEAR(At(field, "CH4", s.x_m + 4, s.y_m, 0),
              At(field, "CH4", s.x_m - 4, s.y_m, 0), 1e-9);
}

}  // namespace
}  // namespace canary::sim
