// An occupancy grid in the ROS map_server format: a PGM image and a YAML
// file beside it, what navigation stacks and map viewers load (map_server's
// map_saver writes the same). Pixels: 0 occupied, 254 free, 205 unknown;
// row 0 is the top of the image (the highest y of the site frame).
#ifndef CANARY_MAPPING_GRID_MAP_EXPORT_H_
#define CANARY_MAPPING_GRID_MAP_EXPORT_H_

#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/result.h"
#include "mapping/grid/occupancy_grid.h"

namespace canary::mapping {

struct MapServerImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // width x height, row-major, top row first.
  double resolution_m = 0.05;
  // Site-frame position of the image's lower-left corner.
  double origin_x_m = 0;
  double origin_y_m = 0;
};

// map_server's thresholds on (255 - pixel) / 255, and the cell
// probabilities that give an occupied or a free pixel.
constexpr double kMapServerOccupiedThresh = 0.65;
constexpr double kMapServerFreeThresh = 0.196;
constexpr int kOccupiedPercent = 65;  // At least: pixel 0.
constexpr int kFreePercent = 20;      // At most: pixel 254.

// The bounding box of the grid's tiles as an image. Errors: "empty_map"
// when it has no tiles; "map_too_large" when the box exceeds 'max_pixels'
// (tiles scattered far apart, from a bad pose). Cost: O(pixels).
Result<MapServerImage> RenderMapServerImage(const OccupancyGrid& map,
                                            int64_t max_pixels = int64_t{1}
                                                                 << 26);

// Binary PGM (P5, maxval 255).
void WritePgm(const MapServerImage& image, std::ostream& out);

// The YAML map_server reads: image (a path relative to the YAML file),
// resolution, origin [x, y, yaw], negate, occupied_thresh, free_thresh.
void WriteMapServerYaml(const MapServerImage& image,
                        std::string_view image_file, std::ostream& out);

// What a map_server YAML says (the keys above; others are ignored).
struct MapServerYaml {
  std::string image;  // As written: relative to the YAML file's folder.
  double resolution_m = 0;
  double origin_x_m = 0, origin_y_m = 0;
  bool negate = false;
  double occupied_thresh = kMapServerOccupiedThresh;
};
// Errors "bad_map_yaml" (with the line) for a missing image or
// resolution, a number that is not one, or a non-zero origin yaw.
Result<MapServerYaml> ReadMapServerYaml(std::istream& in);
// A binary PGM (P5, maxval 255, '#' comments). Error "bad_pgm".
// Resolution and origin are left for the caller (from the YAML).
Result<MapServerImage> ReadPgm(std::istream& in);
// Site-frame centres of the image's occupied pixels (map_server's rule:
// (255 - p) / 255 above occupied_thresh, inverted with negate).
std::vector<std::pair<double, double>> OccupiedPoints(
    const MapServerImage& image, const MapServerYaml& yaml);

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_GRID_MAP_EXPORT_H_
