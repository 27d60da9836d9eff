#include "sim/scenario.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "sim/geometry.h"

namespace canary::sim {
namespace {

TEST(GeometryTest, CastRayFindsNearestSegment) {
  const std::vector<Segment> walls = {
      {{2, -3}, {2, 3}},  // Near.
      {{5, -1}, {5, 1}},  // Behind the first.
  };
  const RayHit hit = CastRay(walls, {0, 0}, 0.0);
  ASSERT_TRUE(hit.hit());
  EXPECT_NEAR(hit.range_m, 2.0, 1e-12);
  EXPECT_EQ(hit.segment, 0u);
  EXPECT_NEAR(hit.cos_incidence, 1.0, 1e-12);
  // Oblique: 45 degrees to the wall's normal.
  const RayHit oblique = CastRay(walls, {0, 0}, std::numbers::pi / 4);
  ASSERT_TRUE(oblique.hit());
  EXPECT_NEAR(oblique.range_m, 2.0 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(oblique.cos_incidence, std::sqrt(0.5), 1e-12);
}

TEST(GeometryTest, CastRayMissesBehindBesideAndBeyondMaxRange) {
  const std::vector<Segment> walls = {{{2, -1}, {2, 1}}};
  EXPECT_FALSE(CastRay(walls, {0, 0}, std::numbers::pi).hit());      // Behind.
  EXPECT_FALSE(CastRay(walls, {0, 0}, std::numbers::pi / 2).hit());  // Beside.
  EXPECT_FALSE(CastRay(walls, {0, 5}, 0.0).hit());       // Passes the end.
  EXPECT_FALSE(CastRay(walls, {0, 0}, 0.0, 1.5).hit());  // Too far.
  EXPECT_TRUE(CastRay(walls, {0, 0}, 0.0, 2.5).hit());
  EXPECT_EQ(CastRay({}, {0, 0}, 0.0).range_m, kNoHit);
}

TEST(GeometryTest, PointInPolygonHandlesConcaveShapes) {
  // An L shape: the square 0..4 minus its upper-right quarter.
  const Polygon l = {{0, 0}, {4, 0}, {4, 2}, {2, 2}, {2, 4}, {0, 4}};
  EXPECT_TRUE(PointInPolygon(l, {1, 1}));
  EXPECT_TRUE(PointInPolygon(l, {3, 1}));
  EXPECT_TRUE(PointInPolygon(l, {1, 3}));
  EXPECT_FALSE(PointInPolygon(l, {3, 3}));  // The notch.
  EXPECT_FALSE(PointInPolygon(l, {-1, 1}));
  EXPECT_FALSE(PointInPolygon(l, {5, 5}));
  EXPECT_FALSE(PointInPolygon({}, {0, 0}));
}

TEST(GeometryTest, DistancesToSegmentsAndWalls) {
  const Segment s{{0, 0}, {4, 0}};
  EXPECT_NEAR(DistanceToSegment({2, 3}, s), 3.0, 1e-12);  // Interior.
  EXPECT_NEAR(DistanceToSegment({7, 4}, s), 5.0, 1e-12);  // Past the end.
  EXPECT_NEAR(DistanceToSegment({1, 1}, Segment{{1, 0}, {1, 0}}), 1.0,
              1e-12);  // Degenerate.
  std::vector<Segment> box;
  AppendPolygonEdges({{0, 0}, {10, 0}, {10, 6}, {0, 6}}, &box);
  EXPECT_EQ(box.size(), 4u);
  EXPECT_NEAR(DistanceToNearestWall(box, {3, 2}), 2.0, 1e-12);
  EXPECT_EQ(DistanceToNearestWall({}, {3, 2}), kNoHit);
  std::vector<Segment> chain;
  AppendPolylineSegments({{0, 0}, {3, 0}, {3, 4}}, &chain);
  EXPECT_EQ(chain.size(), 2u);
  EXPECT_NEAR(PolylineLength({{0, 0}, {3, 0}, {3, 4}}), 7.0, 1e-12);
}

TEST(GeometryTest, SegmentsIntersectCrossingTouchingAndCollinear) {
  const Segment s{{0, 0}, {4, 0}};
  EXPECT_TRUE(SegmentsIntersect(s, {{2, -1}, {2, 1}}));    // Crossing.
  EXPECT_TRUE(SegmentsIntersect(s, {{4, 0}, {5, 3}}));     // End to end.
  EXPECT_TRUE(SegmentsIntersect(s, {{2, 0}, {2, 3}}));     // T.
  EXPECT_TRUE(SegmentsIntersect(s, {{3, 0}, {6, 0}}));     // Overlapping.
  EXPECT_FALSE(SegmentsIntersect(s, {{5, 0}, {6, 0}}));    // Collinear, apart.
  EXPECT_FALSE(SegmentsIntersect(s, {{0, 1}, {4, 1}}));    // Parallel.
  EXPECT_FALSE(SegmentsIntersect(s, {{2, 0.1}, {2, 3}}));  // Short of it.
  EXPECT_TRUE(SegmentsIntersect(s, {{1, 0}, {1, 0}}));     // A point on it.
}

TEST(GeometryTest, SegmentDistanceClearanceAndCrossings) {
  const Segment s{{0, 0}, {4, 0}};
  EXPECT_EQ(SegmentDistance(s, {{2, -1}, {2, 1}}), 0.0);
  EXPECT_NEAR(SegmentDistance(s, {{0, 2}, {4, 3}}), 2.0, 1e-12);
  EXPECT_NEAR(SegmentDistance(s, {{6, 1}, {9, 5}}), std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(SegmentDistance(s, {{2, 1.5}, {2, 1.5}}), 1.5, 1e-12);
  std::vector<Segment> box;
  AppendPolygonEdges({{0, 0}, {10, 0}, {10, 6}, {0, 6}}, &box);
  EXPECT_NEAR(SegmentClearance(box, {{2, 3}, {8, 3}}), 2.0, 1e-12);
  EXPECT_NEAR(SegmentClearance(box, {{2, 1}, {8, 5}}), 1.0, 1e-12);
  EXPECT_EQ(SegmentClearance(box, {{5, 3}, {12, 3}}), 0.0);
  EXPECT_EQ(SegmentClearance({}, s), kNoHit);
  EXPECT_EQ(CountIntersections(box, {{5, 3}, {12, 3}}), 1);
  EXPECT_EQ(CountIntersections(box, {{-1, 3}, {12, 3}}), 2);
  EXPECT_EQ(CountIntersections(box, {{2, 3}, {8, 3}}), 0);
}

TEST(ScenarioTest, MineIsListedAndFoundByName) {
  const std::vector<std::string> names = ScenarioNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "mine"), names.end());
  for (const std::string& name : names) {
    const std::optional<Scenario> s = ScenarioByName(name);
    ASSERT_TRUE(s.has_value()) << name;
    EXPECT_EQ(s->name, name);
  }
  EXPECT_FALSE(ScenarioByName("atlantis").has_value());
}

TEST(ScenarioTest, RayHitsKnownWallsAtKnownDistances) {
  const Scenario mine = MineScenario();
  const std::vector<Segment> walls = WallSegments(mine);
  struct Case {
    Point2 from;
    double angle_rad;
    double range_m;
  };
  const Case cases[] = {
      {{2.5, 2.5}, -std::numbers::pi / 2, 2.5},  // South rib.
      {{2.5, 9.0}, 0.0, 2.5},  // West face of the south-west pillar.
      {{2.5, 9.0}, std::numbers::pi, 2.5},  // West rib south of the portal.
      {{2.5, 15.5}, 0.0, 42.5},  // Along the middle entry to the east rib.
      {{15.5, 2.5},
       std::numbers::pi / 2,
       28.5},                    // Along crosscut 2 to the north rib.
      {{42.0, 28.5}, 0.0, 3.0},  // East rib at the north-east corner.
      {{42.0, 10.0},
       std::numbers::pi / 2,
       21.0},  // Past the rubble to the north rib.
      // Rubble face (45, 19)-(43.6, 20), hit at x 44.5.
      {{44.5, 10.0}, std::numbers::pi / 2, 9.0 + 0.5 / 1.4},
  };
  for (const Case& c : cases) {
    const RayHit hit = CastRay(walls, c.from, c.angle_rad);
    ASSERT_TRUE(hit.hit()) << c.from.x_m << "," << c.from.y_m;
    EXPECT_NEAR(hit.range_m, c.range_m, 1e-9)
        << c.from.x_m << "," << c.from.y_m << " @ " << c.angle_rad;
  }
}

TEST(ScenarioTest, PortalIsOpenToTheYard) {
  const Scenario mine = MineScenario();
  const std::vector<Segment> walls = WallSegments(mine);
  // Westwards out of the portal from inside the mine: nothing within 30 m
  // (the yard is open).
  for (double y : {13.5, 15.5, 17.5}) {
    const RayHit hit = CastRay(walls, {2.5, y}, std::numbers::pi);
    EXPECT_TRUE(!hit.hit() || hit.range_m > 30.0) << y;
  }
  // Just north and south of the portal the wall is there.
  EXPECT_NEAR(CastRay(walls, {2.5, 12.5}, std::numbers::pi).range_m, 2.5, 1e-9);
  EXPECT_NEAR(CastRay(walls, {2.5, 18.5}, std::numbers::pi).range_m, 2.5, 1e-9);
  // From the yard the laser sees into the mine, to the east rib.
  EXPECT_NEAR(CastRay(walls, {-10, 15.5}, 0.0).range_m, 55.0, 1e-9);
}

TEST(ScenarioTest, PillarsFormAThreeByTwoGrid) {
  const Scenario mine = MineScenario();
  for (double x : {9.0, 22.0, 35.0}) {
    for (double y : {9.0, 22.0}) {
      EXPECT_TRUE(InsideObstacle(mine, {x, y})) << x << "," << y;
    }
  }
  // Roadway centres: entries and crosscuts are free.
  for (double x : {2.5, 15.5, 28.5, 42.0}) {
    for (double y : {2.5, 15.5, 28.5}) {
      EXPECT_FALSE(InsideObstacle(mine, {x, y})) << x << "," << y;
    }
  }
  // Roadway width: 5 m between neighbouring pillars.
  const std::vector<Segment> walls = WallSegments(mine);
  EXPECT_NEAR(CastRay(walls, {13.0 + 1e-6, 9.0}, 0.0).range_m, 5.0, 1e-5);
  EXPECT_NEAR(CastRay(walls, {9.0, 13.0 + 1e-6}, std::numbers::pi / 2).range_m,
              5.0, 1e-5);
}

TEST(ScenarioTest, RoutesKeepOneMetreClearance) {
  for (const std::string& name : ScenarioNames()) {
    SCOPED_TRACE(name);
    const Scenario mine = *ScenarioByName(name);
    const std::vector<Segment> walls = WallSegments(mine);
    Polyline path = {{mine.start_pose.x_m, mine.start_pose.y_m}};
    path.insert(path.end(), mine.route.begin(), mine.route.end());
    ASSERT_GE(path.size(), 3u);
    double min_clearance = kNoHit;
    for (std::size_t i = 0; i + 1 < path.size(); ++i) {
      const double length = Distance(path[i], path[i + 1]);
      const int n = static_cast<int>(std::ceil(length / 0.05));
      for (int k = 0; k <= n; ++k) {
        const double f = static_cast<double>(k) / n;
        const Point2 p{path[i].x_m + f * (path[i + 1].x_m - path[i].x_m),
                       path[i].y_m + f * (path[i + 1].y_m - path[i].y_m)};
        ASSERT_FALSE(InsideObstacle(mine, p)) << p.x_m << "," << p.y_m;
        min_clearance =
            std::min(min_clearance, DistanceToNearestWall(walls, p));
      }
    }
    EXPECT_GE(min_clearance, 1.0);
    for (const Point2& w : mine.route) {
      EXPECT_GE(DistanceToNearestWall(walls, w), 1.0) << w.x_m << "," << w.y_m;
    }
  }
}

TEST(ScenarioTest, TheTrueWallsImageHasRockWhereTheMineHasIt) {
  const Scenario mine = MineScenario();
  const mapping::MapServerImage image = TrueWallsImage(mine, 0.1);
  EXPECT_EQ(image.width, 600);   // x -15..45.
  EXPECT_EQ(image.height, 450);  // y -7..38.
  auto pixel = [&](double x, double y) {
    const int col = static_cast<int>((x - image.origin_x_m) / 0.1);
    const int row =
        image.height - 1 - static_cast<int>((y - image.origin_y_m) / 0.1);
    return image.pixels[static_cast<std::size_t>(row) * image.width + col];
  };
  EXPECT_EQ(pixel(9, 9), 0);          // Inside a pillar.
  EXPECT_EQ(pixel(15.5, 15.5), 254);  // A roadway.
  EXPECT_EQ(pixel(0.02, 5), 0);       // The west rib.
  EXPECT_EQ(pixel(0.02, 15.5), 254);  // The portal is open.
}

TEST(ScenarioTest, ThePlantHasSkyEverywhereAndItsSourcesBesideTheRoute) {
  const Scenario plant = PlantScenario();
  EXPECT_NEAR(RouteLength(plant), 285.0, 1e-9);
  Polyline line = {{plant.start_pose.x_m, plant.start_pose.y_m}};
  line.insert(line.end(), plant.route.begin(), plant.route.end());
  for (const Point2& p : line) EXPECT_TRUE(UnderSky(plant, p));
  std::vector<Segment> path;
  AppendPolylineSegments(line, &path);
  ASSERT_EQ(plant.gas_sources.size(), 2u);
  for (const GasSource& source : plant.gas_sources) {
    const Point2 at{source.x_m, source.y_m};
    EXPECT_LE(DistanceToNearestWall(path, at), 2.0) << source.label;
    EXPECT_FALSE(InsideObstacle(plant, at)) << source.label;
  }
  // A ray along the middle lane meets the east fence; one across it meets
  // the south-middle tank's wall (radius 4 at (28, 10), a 16-gon).
  const auto walls = WallSegments(plant);
  EXPECT_NEAR(CastRay(walls, {4, 20}, 0.0).range_m, 56.0, 1e-9);
  EXPECT_NEAR(CastRay(walls, {28, 20}, -std::numbers::pi / 2).range_m, 6.0,
              1e-9);
}

TEST(ScenarioTest, RouteStartsAndEndsInTheYardAndPassesEverySource) {
  const Scenario mine = MineScenario();
  const Point2 start{mine.start_pose.x_m, mine.start_pose.y_m};
  EXPECT_TRUE(UnderSky(mine, start));
  EXPECT_TRUE(UnderSky(mine, mine.route.back()));
  EXPECT_LT(Distance(mine.route.back(), Point2{0, 15.5}), 5.0);  // Portal.
  EXPECT_NEAR(RouteLength(mine), 175.0, 1e-9);

  std::vector<Segment> path;
  Polyline line = {start};
  line.insert(line.end(), mine.route.begin(), mine.route.end());
  AppendPolylineSegments(line, &path);
  std::set<std::string> gases;
  ASSERT_GE(mine.gas_sources.size(), 2u);
  for (const GasSource& source : mine.gas_sources) {
    gases.insert(source.gas);
    const Point2 at{source.x_m, source.y_m};
    EXPECT_LE(DistanceToNearestWall(path, at), 2.0) << source.label;
    // Inside the mine, under the roof, not inside rock.
    EXPECT_FALSE(UnderSky(mine, at)) << source.label;
    EXPECT_FALSE(InsideObstacle(mine, at)) << source.label;
    EXPECT_GT(source.x_m, 0);
    EXPECT_LT(source.x_m, 45);
  }
  EXPECT_TRUE(gases.count("CH4"));
  EXPECT_TRUE(gases.count("H2S"));
  // Sources far apart, so their alarms are distinct.
  EXPECT_GT(Distance({mine.gas_sources[0].x_m, mine.gas_sources[0].y_m},
                     {mine.gas_sources[1].x_m, mine.gas_sources[1].y_m}),
            15.0);
}

TEST(ScenarioTest, SkyOnlyOutsideTheMine) {
  const Scenario mine = MineScenario();
  EXPECT_TRUE(UnderSky(mine, {-10, 15.5}));
  EXPECT_TRUE(UnderSky(mine, {-0.5, 15.5}));
  EXPECT_FALSE(UnderSky(mine, {0.5, 15.5}));  // Under the portal roof.
  EXPECT_FALSE(UnderSky(mine, {22.5, 15.5}));
  EXPECT_FALSE(UnderSky(mine, {-20, 15.5}));  // Off the site.
}

}  // namespace
}  // namespace canary::sim
