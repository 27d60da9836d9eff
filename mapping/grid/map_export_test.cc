#include "mapping/grid/map_export.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "mapping/testing/synthetic_world.h"

namespace canary::mapping {
namespace {

// A 4 m x 3 m room scanned from inside, so the image has all three kinds of
// pixel. Its walls run through the middle of cells, not on their edges.
OccupancyGrid Room() { return testing::ScannedSmallRoom(); }

uint8_t PixelAt(const MapServerImage& image, double x_m, double y_m) {
  const int col = static_cast<int>(
      std::floor((x_m - image.origin_x_m) / image.resolution_m));
  const int row_from_bottom = static_cast<int>(
      std::floor((y_m - image.origin_y_m) / image.resolution_m));
  return image.pixels[static_cast<std::size_t>(
      (image.height - 1 - row_from_bottom) * image.width + col)];
}

TEST(MapExportTest, PixelsAreMapServerValuesTopRowFirst) {
  const OccupancyGrid grid = Room();
  const auto image = RenderMapServerImage(grid);
  ASSERT_TRUE(image.has_value()) << image.error().message;
  EXPECT_EQ(image->width % 64, 0);
  EXPECT_EQ(static_cast<std::size_t>(image->width * image->height),
            image->pixels.size());
  EXPECT_EQ(PixelAt(*image, 2.0, 1.5), 254);  // Free inside.
  EXPECT_EQ(PixelAt(*image, 4.025, 1.5), 0);  // The east wall.
  EXPECT_EQ(PixelAt(*image, 2.0, 3.025), 0);  // The north wall, near the top.
  EXPECT_EQ(PixelAt(*image, 6.0, 1.5), 205);  // Beyond: never seen.
  // The north wall is in an upper row than the south one.
  const int col = static_cast<int>((2.0 - image->origin_x_m) / 0.05);
  int first_wall_row = -1;
  for (int row = 0; row < image->height; ++row) {
    if (image->pixels[static_cast<std::size_t>(row * image->width + col)] ==
        0) {
      first_wall_row = row;
      break;
    }
  }
  EXPECT_EQ(
      first_wall_row,
      image->height - 1 -
          static_cast<int>(std::floor((3.025 - image->origin_y_m) / 0.05)));
}

TEST(MapExportTest, PgmAndYamlAreWhatMapServerReads) {
  const auto image = RenderMapServerImage(Room());
  ASSERT_TRUE(image.has_value());
  std::ostringstream pgm;
  WritePgm(*image, pgm);
  const std::string header = "P5\n" + std::to_string(image->width) + " " +
                             std::to_string(image->height) + "\n255\n";
  ASSERT_EQ(pgm.str().substr(0, header.size()), header);
  EXPECT_EQ(pgm.str().size(), header.size() + image->pixels.size());
  EXPECT_EQ(static_cast<uint8_t>(pgm.str()[header.size()]), image->pixels[0]);

  std::ostringstream yaml;
  WriteMapServerYaml(*image, "occupancy.pgm", yaml);
  std::ostringstream origin;
  origin << "origin: [" << image->origin_x_m << ", " << image->origin_y_m
         << ", 0.0]";
  const std::string y = yaml.str();
  EXPECT_NE(y.find("image: occupancy.pgm\n"), std::string::npos);
  EXPECT_NE(y.find("resolution: 0.05\n"), std::string::npos);
  EXPECT_NE(y.find(origin.str()), std::string::npos);
  EXPECT_NE(y.find("negate: 0\n"), std::string::npos);
  EXPECT_NE(y.find("occupied_thresh: 0.65\n"), std::string::npos);
  EXPECT_NE(y.find("free_thresh: 0.196\n"), std::string::npos);
  // map_server's reading of the three pixel values with those thresholds.
  EXPECT_GT((255 - 0) / 255.0, kMapServerOccupiedThresh);
  EXPECT_LT((255 - 254) / 255.0, kMapServerFreeThresh);
  const double unknown = (255 - 205) / 255.0;
  EXPECT_TRUE(unknown >= kMapServerFreeThresh &&
              unknown <= kMapServerOccupiedThresh);
}

// What the station writes reads back: the walls are where the room has
// them (for gas-map barriers, canary-gasmap --walls).
TEST(MapExportTest, AWrittenMapReadsBackWithItsWalls) {
  const OccupancyGrid grid = Room();
  auto image = RenderMapServerImage(grid);
  ASSERT_TRUE(image);
  std::stringstream pgm, yaml;
  WritePgm(*image, pgm);
  WriteMapServerYaml(*image, "room.pgm", yaml);
  auto y = ReadMapServerYaml(yaml);
  ASSERT_TRUE(y) << y.error().message;
  EXPECT_EQ(y->image, "room.pgm");
  EXPECT_DOUBLE_EQ(y->resolution_m, image->resolution_m);
  EXPECT_DOUBLE_EQ(y->origin_x_m, image->origin_x_m);
  auto back = ReadPgm(pgm);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->width, image->width);
  EXPECT_EQ(back->pixels, image->pixels);
  const auto points = OccupiedPoints(*back, *y);
  ASSERT_GT(points.size(), 100u);
  for (const auto& [x, yy] : points) {
    // On one of the four walls, to a cell.
    const double d = std::min({std::abs(x - 0.025), std::abs(x - 4.025),
                               std::abs(yy - 0.025), std::abs(yy - 3.025)});
    EXPECT_LT(d, 0.06) << x << ", " << yy;
  }
  std::stringstream no_image("resolution: 0.05\n"),
      bad_origin("image: a.pgm\nresolution: 0.05\norigin: [1, 2]\n"),
      rotated("image: a.pgm\nresolution: 0.05\norigin: [0, 0, 0.3]\n");
  EXPECT_FALSE(ReadMapServerYaml(no_image));
  auto e = ReadMapServerYaml(bad_origin);
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("line 3"), std::string::npos);
  EXPECT_FALSE(ReadMapServerYaml(rotated));
  std::stringstream p2("P2\n1 1\n255\n0\n"), short_pgm("P5\n4 4\n255\nab");
  EXPECT_FALSE(ReadPgm(p2));
  EXPECT_FALSE(ReadPgm(short_pgm));
}

TEST(MapExportTest, EmptyAndScatteredMapsAreRefused) {
  const auto empty = RenderMapServerImage(OccupancyGrid({}));
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, "empty_map");
  // Two tiles a kilometre apart: a bounding box of 20000 x 64 cells.
  OccupancyGrid grid({});
  testing::ScanSpec spec;
  const std::vector<testing::Segment> wall = {{1, -1, 1, 1}};
  grid.InsertScan({0, 0, 0}, testing::CastScan(wall, {0, 0, 0}, spec, 1));
  const std::vector<testing::Segment> far = {{1001, -1, 1001, 1}};
  grid.InsertScan({1000, 0, 0}, testing::CastScan(far, {1000, 0, 0}, spec, 2));
  const auto big = RenderMapServerImage(grid, 1'000'000);
  ASSERT_FALSE(big.has_value());
  EXPECT_EQ(big.error().code, "map_too_large");
  EXPECT_TRUE(RenderMapServerImage(grid, int64_t{1} << 26).has_value());
}

}  // namespace
}  // namespace canary::mapping
