#include "server/core/gas_maps.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace canary::server {
namespace {

// A plume of H2S along a corridor: 40 ppm excess at x = 10 m over 0.5 ppm.
void FillCorridor(GasMaps* maps) {
  double t = 0;
  for (int lane = 0; lane < 3; ++lane) {
    for (int i = 0; i <= 80; ++i) {
      const double x = i * 0.25;
      const double y = lane * 0.5;
      const double d = x - 10;
      const double ppm = 0.5 + 40 * std::exp(-d * d / 4);
      ASSERT_TRUE(maps->Add("H2S", "ppm", x, y, ppm, t).has_value());
      t += 0.5;
    }
  }
}

TEST(GasMapsTest, FindsTheSourceAboveTheFloorAndCachesTheDrawing) {
  GasMaps maps;
  FillCorridor(&maps);
  const auto list = maps.List();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].gas, "H2S");
  EXPECT_EQ(list[0].readings, 243u);
  EXPECT_DOUBLE_EQ(list[0].max_x_m, 20);

  auto drawn = maps.Render("H2S", 5.0);  // Half of H2S's A1 (10 ppm).
  ASSERT_TRUE(drawn.has_value()) << drawn.error().message;
  const auto& m = **drawn;
  ASSERT_FALSE(m.mean_sources.empty());
  EXPECT_NEAR(m.mean_sources[0].x_m, 10, 0.5);
  EXPECT_GT(m.mean_sources[0].value, 20);
  EXPECT_EQ(m.raster.mean.size(),
            static_cast<std::size_t>(m.raster.width) * m.raster.height);
  // The drawing covers the readings and two kernel widths around them.
  EXPECT_LE(m.raster.origin_x_m, -2.0);
  // Cached until the next reading.
  EXPECT_EQ(maps.Render("H2S", 5.0)->get(), drawn->get());
  ASSERT_TRUE(maps.Add("H2S", "ppm", 5, 0, 1, 200).has_value());
  EXPECT_NE(maps.Render("H2S", 5.0)->get(), drawn->get());
  // A floor above the plume: no suspected source. NaN (oxygen): none.
  EXPECT_TRUE((*maps.Render("H2S", 100.0))->mean_sources.empty());
  EXPECT_TRUE((*maps.Render("H2S", std::nan("")))->mean_sources.empty());
  EXPECT_TRUE((*maps.Render("H2S", std::nan("")))->variance_sources.empty());
}

// The planner's keep-out is the map as drawn: the dashboard's drawing is
// reused (its sources' floor does not change the raster) and stays cached.
TEST(GasMapsTest, AvoidanceIsTheNewestDrawingAndKeepsTheDashboardsCache) {
  GasMaps maps;
  auto none = maps.Avoidance("H2S", 10, 1);
  ASSERT_FALSE(none.has_value());
  EXPECT_EQ(none.error().code, "bad_field");
  EXPECT_NE(none.error().message.find("'H2S'"), std::string::npos);

  FillCorridor(&maps);
  // None drawn yet: drawn now.
  auto first = maps.Avoidance("H2S", 10, 1.5);
  ASSERT_TRUE(first.has_value()) << first.error().message;
  EXPECT_DOUBLE_EQ(first->level, 10);
  EXPECT_DOUBLE_EQ(first->sigmas, 1.5);
  const auto& g = first->gas;
  ASSERT_EQ(g.mean.size(), static_cast<std::size_t>(g.width) * g.height);
  const int64_t at_source = g.CellIndex(10, 0.5);
  const int64_t far_off = g.CellIndex(1, 0.5);
  ASSERT_GE(at_source, 0);
  ASSERT_GE(far_off, 0);
  EXPECT_GT(g.mean[static_cast<std::size_t>(at_source)], 10);
  EXPECT_LT(g.mean[static_cast<std::size_t>(far_off)], 10);

  auto drawn = maps.Render("H2S", 5.0);
  ASSERT_TRUE(drawn.has_value());
  auto second = maps.Avoidance("H2S", 20, 1);
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->gas.mean, (*drawn)->raster.mean);
  EXPECT_EQ(maps.Render("H2S", 5.0)->get(), drawn->get());  // Still cached.
  EXPECT_FALSE(maps.Avoidance("CO", 10, 1).has_value());
}

// A flagged sensor's readings are mapped like any other (hiding them could
// hide gas), and counted, so the map can say how much rests on them.
TEST(GasMapsTest, FlaggedReadingsAreMappedAndCounted) {
  GasMaps trusted, mixed;
  FillCorridor(&trusted);
  FillCorridor(&mixed);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(trusted.Add("H2S", "ppm", 10, 0.5, 30, 500 + i));
    ASSERT_TRUE(mixed.Add("H2S", "ppm", 10, 0.5, 30, 500 + i, true));
  }
  // A refused reading is not counted.
  EXPECT_FALSE(mixed.Add("H2S", "ppm", 10, 0.5, -1, 600, true));
  EXPECT_EQ(trusted.List()[0].flagged_readings, 0u);
  EXPECT_EQ(mixed.List()[0].flagged_readings, 5u);
  EXPECT_EQ(mixed.List()[0].readings, 248u);
  const auto a = trusted.Render("H2S", 5.0);
  const auto b = mixed.Render("H2S", 5.0);
  ASSERT_TRUE(a && b);
  EXPECT_EQ((*b)->flagged_readings, 5u);
  EXPECT_EQ((*a)->raster.mean, (*b)->raster.mean);  // The same map.
}

TEST(GasMapsTest, RefusesWhatWouldCorruptAMap) {
  GasMapsOptions options;
  options.max_gases = 2;
  options.max_readings = 3;
  GasMaps maps(options);
  ASSERT_TRUE(maps.Add("CH4", "%vol", 0, 0, 0.1, 0).has_value());
  EXPECT_EQ(maps.Add("CH4", "ppm", 0, 0, 1000, 1).error().code,
            "unit_mismatch");
  EXPECT_EQ(maps.Add("CH4", "%vol", 0, 0, -1, 1).error().code,
            "bad_gas_reading");
  EXPECT_EQ(maps.Add("CH4", "%vol", 0, 0, std::nan(""), 1).error().code,
            "bad_gas_reading");
  EXPECT_EQ(maps.Add("CH4", "%vol", 1e9, 0, 0.1, 1).error().code,
            "position_outside_map");
  ASSERT_TRUE(maps.Add("O2", "%vol", 0, 0, 20.9, 0).has_value());
  EXPECT_EQ(maps.Add("CO", "ppm", 0, 0, 1, 0).error().code, "too_many_gases");
  ASSERT_TRUE(maps.Add("CH4", "%vol", 1, 0, 0.1, 2).has_value());
  ASSERT_TRUE(maps.Add("CH4", "%vol", 2, 0, 0.1, 3).has_value());
  EXPECT_EQ(maps.Add("CH4", "%vol", 3, 0, 0.1, 4).error().code, "gas_map_full");
  // Nothing refused reached the map.
  for (const auto& m : maps.List()) {
    if (m.gas == "CH4") {
      EXPECT_EQ(m.readings, 3u);
    }
  }
  EXPECT_EQ(maps.Render("NO2", 1).error().code, "unknown_gas");
}

// A loop closure puts the corridor's plume 3 m further along: moving the
// readings moves the suspected source with them.
TEST(GasMapsTest, MovedReadingsMoveTheSource) {
  GasMaps maps;
  std::vector<GasReadingRef> refs;
  for (int i = 0; i <= 80; ++i) {
    const double x = i * 0.25, d = x - 10;
    auto ref = maps.Add("H2S", "ppm", x, 0, 0.5 + 40 * std::exp(-d * d / 4), i);
    ASSERT_TRUE(ref);
    EXPECT_EQ(ref->index, static_cast<uint32_t>(i));
    refs.push_back(*ref);
  }
  auto before = maps.Render("H2S", 5.0);
  ASSERT_TRUE(before && !(*before)->mean_sources.empty());
  EXPECT_NEAR((*before)->mean_sources[0].x_m, 10, 0.5);
  for (const auto& ref : refs) {
    const double x = ref.index * 0.25;
    auto moved = maps.Move(ref, x + 3, 0, 0.05);
    ASSERT_TRUE(moved);
    EXPECT_TRUE(*moved);
  }
  // Within min_move of where it is: left alone.
  EXPECT_FALSE(*maps.Move(refs[0], 3.01, 0, 0.05));
  auto after = maps.Render("H2S", 5.0);
  ASSERT_TRUE(after && !(*after)->mean_sources.empty());
  EXPECT_NE(after->get(), before->get());  // Drawn again.
  EXPECT_NEAR((*after)->mean_sources[0].x_m, 13, 0.5);
  EXPECT_FALSE(maps.Move({7, 0}, 0, 0, 0));     // No such gas.
  EXPECT_FALSE(maps.Move({0, 999}, 0, 0, 0));   // No such reading.
  EXPECT_FALSE(maps.Move(refs[1], 1e9, 0, 0));  // Off the map.
}

}  // namespace
}  // namespace canary::server
