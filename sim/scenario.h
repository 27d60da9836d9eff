// A simulated site: walls and obstacles, where the sky (GPS) is visible, gas
// sources, ventilation, and the route the robot drives. Plain data plus a
// few queries; the built-in scenarios are pure functions.
//
// Frame: the site frame of docs/live-protocol.md (x east, y north, metres,
// yaw counter-clockwise from +x in radians). Gas concentrations are in the
// unit named next to them ("%vol" or "ppm").
#ifndef CANARY_SIM_SCENARIO_H_
#define CANARY_SIM_SCENARIO_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mapping/grid/map_export.h"
#include "mapping/sensor/pose_2d.h"
#include "sim/geometry.h"

namespace canary::sim {

// Shape of one source's plume; see gas_field.h for the model. The defaults
// give an above-alarm region a few metres across for a source whose peak is
// 3-4 times the alarm threshold.
struct PlumeParameters {
  // Crosswind standard deviation at the source, metres (the gas is mixed
  // across part of the roadway already at the source).
  double source_width_m = 2.0;
  // Growth of the crosswind standard deviation per metre downwind, m/m.
  double spread_per_m = 0.25;
  // e-folding length of the centreline concentration downwind, metres (on
  // top of the dilution by the widening plume).
  double downwind_decay_m = 8.0;
  // e-folding length upwind (back-diffusion against the airflow), metres.
  double upwind_decay_m = 2.5;
  // Slow sideways swing of the plume axis: amplitude in radians, period in
  // seconds, phase in radians. 0 amplitude = steady plume.
  double meander_amplitude_rad = 0.15;
  double meander_period_s = 120.0;
  double meander_phase_rad = 0.0;
};

struct GasSource {
  std::string label;  // What it is, for logs: "roof-fall feeder".
  std::string gas;    // "CH4", "H2S", ...
  std::string unit;   // "%vol" or "ppm"; must match the gas's background unit.
  double x_m = 0;     // Site frame.
  double y_m = 0;
  double peak_concentration = 0;  // Excess over background at the source.
  PlumeParameters plume;
};

struct BackgroundGas {
  std::string gas;   // "O2", "CH4", "H2S", ...
  std::string unit;  // "%vol" or "ppm".
  double concentration = 0;
};

// Uniform airflow through the whole section.
struct Ventilation {
  // Direction the air flows towards, radians counter-clockwise from +x.
  double direction_rad = 0;
  // Air speed, m/s. Delays the plume meander downwind (see gas_field.h);
  // at or below 0.05 m/s the plumes are isotropic (still air).
  double speed_mps = 1.0;
};

struct Scenario {
  std::string name;
  std::string description;
  // Solid obstacles (pillars, rubble, vehicles): closed polygons.
  std::vector<Polygon> obstacles;
  // Walls (ribs, highwall): open polylines, so openings such as a portal are
  // simply gaps between polylines.
  std::vector<Polyline> walls;
  // Where satellites are visible (GPS works): outdoors.
  std::vector<Rect> sky_regions;
  std::vector<GasSource> gas_sources;
  std::vector<BackgroundGas> background;
  Ventilation ventilation;
  // The extent of the site worth mapping, metres.
  Rect bounds;
  // The robot's true pose at t = 0, site frame.
  mapping::Pose2D start_pose;
  // Waypoints to visit in order, site frame, starting after start_pose.
  std::vector<Point2> route;
  // Heights for the UAV's depth camera (walls and obstacles are extruded
  // from the floor at z = 0): a roof over everything but the sky regions
  // (0: none, open above), and how high walls and obstacles stand.
  double roof_height_m = 0;
  double wall_height_m = 3.0;
  // Where the station's radio reaches into the workings (the station stands
  // outside): the robot's link quality falls with the distance from here
  // and with the walls in between (see LinkQualityPct in robot_model.h).
  // nullopt: the start position.
  std::optional<Point2> radio_portal;
};

// All wall polylines and obstacle edges as segments, for ray casting.
std::vector<Segment> WallSegments(const Scenario& scenario);
// True if `p` lies inside any obstacle polygon.
bool InsideObstacle(const Scenario& scenario, Point2 p);
// True if `p` lies in a sky region (GPS visible).
bool UnderSky(const Scenario& scenario, Point2 p);
// Length of start_pose -> route[0] -> ... -> route.back(), metres.
double RouteLength(const Scenario& scenario);

// "mine": a room-and-pillar coal mine section, 45 m x 31 m, with a portal
// in the west wall to an outdoor yard. Layout (site frame, metres):
//   - Mine ribs: x 0..45, y 0..31; west wall x = 0 with the portal gap
//     y 13..18; the west wall continues as the highwall y -7..38.
//   - Pillars 8 m x 8 m at x 5..13, 18..26, 31..39 times y 5..13, 18..26;
//     entries (east-west) y 0..5, 13..18, 26..31; crosscuts (north-south)
//     x 0..5, 13..18, 26..31 and the 6 m wide east end x 39..45.
//   - Roof-fall rubble against the east rib, y 19..24.
//   - Yard (sky, GPS) x -15..0, y -7..38, with a parked mantrip and a
//     stockpile.
//   - CH4 3 %vol from a feeder at the rubble (42.9, 21.5); H2S 40 ppm from a
//     sump (27.2, 9.0) in crosscut x 26..31. Background O2 20.9 %vol,
//     CH4 0.05 %vol, H2S 0 ppm. Intake air flows east at 1 m/s.
//   - Start (-10, 15.5) facing east; the route enters by the portal, loops
//     the outer entries and the southern crosscuts and leaves by the portal
//     to (-3, 15.5): 175 m; at 0.5 m/s with the turns the robot takes
//     about 364 s (6 min) of simulated time.
//   - The station's radio reaches the mine through the portal, (0, 15.5).
Scenario MineScenario();

// "drift": a haulage drift loop for SLAM, 150 m x 40 m around a block of
// coal (x 4..146, y 4..36), 4 m wide. The straights are 142 m long and
// featureless: a 30 m laser sees two parallel ribs and no end, so scan
// matching cannot tell how far the robot went and only closing the loop
// can. One refuge chamber (north rib, x 70..76), one dead-end heading
// (south rib, x 100..104, 8 m deep). CH4 2.5 %vol from a seam at the east
// end (148.5, 20). No GPS. Start (2, 8) facing south; the route goes once
// round counter-clockwise and 30 m past the start:
// 400 m, about 14 min at 0.5 m/s.
Scenario DriftScenario();

// "plant": an outdoor tank farm, 60 m x 40 m inside a fence (gate in the
// west fence, y 18..22), six tanks 8 m across at x 12, 28, 44 and y 10, 30.
// GPS everywhere, so the station can tie the site frame to WGS84 from the
// fixes. H2S 40 ppm from a flange (28, 18) in the middle lane, CH4 3 %vol
// from a valve (44, 35) by the north lane; wind east at 2 m/s. Start
// (-6, 20) outside the gate facing east; the route loops the outer lanes,
// then the middle lane, and leaves by the gate: 285 m, about 10 min.
Scenario PlantScenario();

// The scenario's true walls and obstacles as an occupancy image (ROS
// map_server pixels: 0 occupied, 254 free) over its bounds at resolution_m:
// what a perfect map of the site would show. Cost: pixels x segments.
mapping::MapServerImage TrueWallsImage(const Scenario& scenario,
                                       double resolution_m);

// Names of the built-in scenarios, for --help and validation.
std::vector<std::string> ScenarioNames();
// The built-in scenario called `name`, or nullopt.
std::optional<Scenario> ScenarioByName(std::string_view name);

}  // namespace canary::sim

#endif  // CANARY_SIM_SCENARIO_H_
