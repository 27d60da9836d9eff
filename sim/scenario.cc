#include "sim/scenario.h"

#include <cmath>
#include <numbers>
#include <utility>

namespace canary::sim {
namespace {

Polygon Box(double min_x_m, double min_y_m, double max_x_m, double max_y_m) {
  return {{min_x_m, min_y_m},
          {max_x_m, min_y_m},
          {max_x_m, max_y_m},
          {min_x_m, max_y_m}};
}

}  // namespace

std::vector<Segment> WallSegments(const Scenario& scenario) {
  std::vector<Segment> segments;
  for (const Polyline& wall : scenario.walls) {
    AppendPolylineSegments(wall, &segments);
  }
  for (const Polygon& obstacle : scenario.obstacles) {
    AppendPolygonEdges(obstacle, &segments);
  }
  return segments;
}

bool InsideObstacle(const Scenario& scenario, Point2 p) {
  for (const Polygon& obstacle : scenario.obstacles) {
    if (PointInPolygon(obstacle, p)) return true;
  }
  return false;
}

bool UnderSky(const Scenario& scenario, Point2 p) {
  for (const Rect& sky : scenario.sky_regions) {
    if (sky.Contains(p)) return true;
  }
  return false;
}

double RouteLength(const Scenario& scenario) {
  Polyline path;
  path.push_back({scenario.start_pose.x_m, scenario.start_pose.y_m});
  path.insert(path.end(), scenario.route.begin(), scenario.route.end());
  return PolylineLength(path);
}

Scenario MineScenario() {
  Scenario s;
  s.name = "mine";
  s.description =
      "Room-and-pillar coal mine section 45 m x 31 m, 3 x 2 pillars, portal "
      "to an outdoor yard in the west; CH4 feeder at an east-end roof fall, "
      "H2S from a sump in a crosscut";

  // Ribs and highwall. The portal is the gap y 13..18 in the west wall.
  s.walls = {
      // Highwall north of the portal, continuing as the west rib.
      {{0, 38}, {0, 18}},
      // West rib and highwall south of the portal.
      {{0, 13}, {0, -7}},
      // North, east and south ribs.
      {{0, 31}, {45, 31}, {45, 0}, {0, 0}},
  };

  // Pillars: 3 columns (x) by 2 rows (y), 8 m square, 5 m roadways.
  for (double x0 : {5.0, 18.0, 31.0}) {
    for (double y0 : {5.0, 18.0}) {
      s.obstacles.push_back(Box(x0, y0, x0 + 8, y0 + 8));
    }
  }
  // Roof-fall rubble heaped against the east rib.
  s.obstacles.push_back({{45, 19}, {43.6, 20.0}, {43.4, 22.5}, {45, 24}});
  // Yard: a parked mantrip and a coal stockpile.
  s.obstacles.push_back(Box(-12, 19.5, -7, 21.5));
  s.obstacles.push_back({{-13, 6}, {-9, 5}, {-7, 8}, {-10, 10.5}, {-13.5, 9}});

  s.sky_regions = {Rect{-15, -7, 0, 38}};
  s.bounds = Rect{-15, -7, 45, 38};
  s.roof_height_m = 3.2;  // Room-and-pillar workings in a 3 m seam.
  s.wall_height_m = 3.2;

  s.background = {
      {"O2", "%vol", 20.9},
      {"CH4", "%vol", 0.05},
      {"H2S", "ppm", 0.0},
  };

  GasSource ch4;
  ch4.label = "roof-fall feeder";
  ch4.gas = "CH4";
  ch4.unit = "%vol";
  ch4.x_m = 42.9;
  ch4.y_m = 21.5;
  ch4.peak_concentration = 3.0;
  ch4.plume.meander_phase_rad = 0.0;
  s.gas_sources.push_back(ch4);

  GasSource h2s;
  h2s.label = "sump";
  h2s.gas = "H2S";
  h2s.unit = "ppm";
  h2s.x_m = 27.2;
  h2s.y_m = 9.0;
  h2s.peak_concentration = 40.0;
  h2s.plume.downwind_decay_m = 6.0;  // Heavy gas from a puddle: short plume.
  h2s.plume.meander_phase_rad = 2.0;
  s.gas_sources.push_back(h2s);

  s.ventilation = Ventilation{.direction_rad = 0.0, .speed_mps = 1.0};

  s.start_pose = mapping::Pose2D{.x_m = -10, .y_m = 15.5, .yaw_rad = 0};
  s.route = {
      {-3.0, 15.5},  // Approach the portal.
      {2.5, 15.5},   // Inside: west crosscut.
      {2.5, 28.5},   // North-west corner.
      {42.0, 28.5},  // Along the north entry to the east end.
      {42.0, 2.5},   // South along the east end, past the CH4 feeder.
      {28.5, 2.5},   // West along the south entry.
      {28.5, 15.5},  // North up crosscut 3, past the H2S sump.
      {15.5, 15.5},  // West along the middle entry.
      {15.5, 2.5},   // South down crosscut 2.
      {2.5, 2.5},    // West along the south entry.
      {2.5, 15.5},   // North to the portal.
      {-3.0, 15.5},  // Out into the yard.
  };
  s.radio_portal = Point2{0.0, 15.5};
  return s;
}

Scenario DriftScenario() {
  Scenario s;
  s.name = "drift";
  s.description =
      "Haulage drift loop 150 m x 40 m, 4 m wide, with 142 m straights "
      "that a 30 m laser sees no end of; one refuge chamber, one dead-end "
      "heading; CH4 from a seam at the far end";
  // The outer rib as one polyline: south rib with a dead-end heading at
  // x 100..104 (8 m deep), east rib, north rib with a 6 x 3 m refuge
  // chamber at x 70..76, west rib.
  s.walls = {{{0, 0},
              {100, 0},
              {100, -8},
              {104, -8},
              {104, 0},
              {150, 0},
              {150, 40},
              {76, 40},
              {76, 43},
              {70, 43},
              {70, 40},
              {0, 40},
              {0, 0}}};
  // The block of coal the loop runs around.
  s.obstacles.push_back(Box(4, 4, 146, 36));
  s.bounds = Rect{-1, -9, 151, 44};
  s.roof_height_m = 3.0;
  s.wall_height_m = 3.0;
  s.background = {
      {"O2", "%vol", 20.9},
      {"CH4", "%vol", 0.05},
      {"H2S", "ppm", 0.0},
  };
  GasSource ch4;
  ch4.label = "seam feeder";
  ch4.gas = "CH4";
  ch4.unit = "%vol";
  ch4.x_m = 148.5;
  ch4.y_m = 20.0;
  ch4.peak_concentration = 2.5;
  s.gas_sources.push_back(ch4);
  s.ventilation = Ventilation{.direction_rad = 0.0, .speed_mps = 1.5};
  // Once round counter-clockwise from the west side, and 30 m on past the
  // start, so the loop closes with overlap.
  s.start_pose =
      mapping::Pose2D{.x_m = 2, .y_m = 8, .yaw_rad = -std::numbers::pi / 2};
  s.route = {
      {2, 2}, {148, 2}, {148, 38}, {2, 38}, {2, 2}, {32, 2},
  };
  s.radio_portal = Point2{2, 8};
  return s;
}

Scenario PlantScenario() {
  Scenario s;
  s.name = "plant";
  s.description =
      "Outdoor tank farm of a chemical plant, 60 m x 40 m inside a fence "
      "with a gate in the west; six round tanks in two rows; H2S from a "
      "leaking flange, CH4 from a gas-line valve; GPS everywhere";
  // The fence, open at the gate y 18..22.
  s.walls = {{{0, 22}, {0, 40}, {60, 40}, {60, 0}, {0, 0}, {0, 18}}};
  // Tanks: 8 m across, drawn as 16-gons.
  for (double cx : {12.0, 28.0, 44.0}) {
    for (double cy : {10.0, 30.0}) {
      Polygon tank;
      for (int k = 0; k < 16; ++k) {
        const double a = 2 * std::numbers::pi * k / 16;
        tank.push_back({cx + 4 * std::cos(a), cy + 4 * std::sin(a)});
      }
      s.obstacles.push_back(std::move(tank));
    }
  }
  s.bounds = Rect{-10, -2, 62, 42};
  s.roof_height_m = 0;     // Open sky.
  s.wall_height_m = 10.0;  // The tanks; the fence is lower.
  s.sky_regions = {s.bounds};
  s.background = {
      {"O2", "%vol", 20.9},
      {"CH4", "%vol", 0.0002},  // The atmosphere's 2 ppm.
      {"H2S", "ppm", 0.0},
  };
  GasSource h2s;
  h2s.label = "sour-water line flange";
  h2s.gas = "H2S";
  h2s.unit = "ppm";
  h2s.x_m = 28.0;
  h2s.y_m = 18.0;
  h2s.peak_concentration = 40.0;
  h2s.plume.meander_phase_rad = 1.0;
  s.gas_sources.push_back(h2s);
  GasSource ch4;
  ch4.label = "fuel-gas valve";
  ch4.gas = "CH4";
  ch4.unit = "%vol";
  ch4.x_m = 44.0;
  ch4.y_m = 35.0;
  ch4.peak_concentration = 3.0;
  ch4.plume.meander_phase_rad = 2.5;
  s.gas_sources.push_back(ch4);
  s.ventilation = Ventilation{.direction_rad = 0.0, .speed_mps = 2.0};

  s.start_pose = mapping::Pose2D{.x_m = -6, .y_m = 20, .yaw_rad = 0};
  s.route = {
      {4, 20},   // Through the gate.
      {4, 37},   // North along the west fence.
      {56, 37},  // East along the north lane, past the valve.
      {56, 3},   // South along the east fence.
      {4, 3},    // West along the south lane.
      {4, 20},   // North to the gate.
      {52, 20},  // East along the middle lane, past the flange.
      {-3, 20},  // Back out of the gate.
  };
  return s;
}

mapping::MapServerImage TrueWallsImage(const Scenario& scenario,
                                       double resolution_m) {
  mapping::MapServerImage image;
  const Rect& b = scenario.bounds;
  image.resolution_m = resolution_m;
  image.origin_x_m = b.min_x_m;
  image.origin_y_m = b.min_y_m;
  image.width =
      static_cast<int>(std::ceil((b.max_x_m - b.min_x_m) / resolution_m));
  image.height =
      static_cast<int>(std::ceil((b.max_y_m - b.min_y_m) / resolution_m));
  image.pixels.assign(static_cast<std::size_t>(image.width) * image.height,
                      254);
  const std::vector<Segment> walls = WallSegments(scenario);
  for (int row = 0; row < image.height; ++row) {
    for (int col = 0; col < image.width; ++col) {
      const Point2 p{b.min_x_m + (col + 0.5) * resolution_m,
                     b.min_y_m + (image.height - 1 - row + 0.5) * resolution_m};
      // A wall on a pixel border marks both pixels: no gap to leak through.
      if (InsideObstacle(scenario, p) ||
          DistanceToNearestWall(walls, p) <= 0.5 * resolution_m + 1e-9) {
        image.pixels[static_cast<std::size_t>(row) * image.width + col] = 0;
      }
    }
  }
  return image;
}

std::vector<std::string> ScenarioNames() { return {"mine", "drift", "plant"}; }

std::optional<Scenario> ScenarioByName(std::string_view name) {
  if (name == "mine") return MineScenario();
  if (name == "drift") return DriftScenario();
  if (name == "plant") return PlantScenario();
  return std::nullopt;
}

}  // namespace canary::sim
