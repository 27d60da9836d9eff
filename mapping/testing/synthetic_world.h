// Test support for mapping/: worlds made of wall segments and exact laser
// scans of them, so scan matching and SLAM can be checked against a known
// truth.
#ifndef CANARY_MAPPING_TESTING_SYNTHETIC_WORLD_H_
#define CANARY_MAPPING_TESTING_SYNTHETIC_WORLD_H_

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/point_2d.h"
#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"

namespace canary::mapping::testing {

struct Segment {
  double x0, y0, x1, y1;
};

struct ScanSpec {
  int beams = 360;
  double fov_rad = 2 * M_PI;  // Centred on the sensor's +x axis.
  double max_range_m = 30;
  double noise_m = 0;  // Gaussian range noise.
};

// A scan of 'world' from 'sensor_pose'; beams without a hit within range get
// max_range_m + 1 (no return). Deterministic for 'seed'.
LaserScan CastScan(const std::vector<Segment>& world, const Pose2D& sensor_pose,
                   const ScanSpec& spec, uint32_t seed = 1);

// A 4 m x 3 m room (walls through the middle of 5 cm cells), and a grid of
// it scanned five times from its middle.
std::vector<Segment> SmallRoom();
OccupancyGrid ScannedSmallRoom();

// A 10 m x 6 m hall with a cross wall at x = 5 and a door of door_m in its
// middle (y 3), scanned from both sides.
OccupancyGrid HallWithDoor(double door_m);

// A closed 10 m x 6 m hall, with a 0.6 m crate whose corner is at 'crate'
// if given, scanned three times from each quarter's middle.
OccupancyGrid ScannedHall(
    std::optional<std::pair<double, double>> crate = std::nullopt);

// The distance from (x, y) to the nearest wall.
double DistanceToWalls(const std::vector<Segment>& world, double x, double y);

}  // namespace canary::mapping::testing

#endif  // CANARY_MAPPING_TESTING_SYNTHETIC_WORLD_H_
