#include "server/api/map_downloads.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <cmath>
#include <sstream>

#include "mapping/testing/synthetic_world.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;

HttpRequest Get(const std::string& target) {
  return HttpRequest{http::verb::get, target, 11};
}

TEST(MapDownloadsTest, TheTrajectoryIsTumWithTheYawAsAQuaternion) {
  const std::vector<mapping::StampedPose> poses{
      {1.8e9 + 0.5, {1.25, -2, M_PI / 2}}, {1.8e9 + 1.5, {2, -2, 0}}};
  std::istringstream text(TumTrajectory(poses));
  std::string line;
  std::vector<std::string> data;
  while (std::getline(text, line)) {
    if (!line.empty() && line[0] != '#') data.push_back(line);
  }
  ASSERT_EQ(data.size(), 2u);
  std::istringstream first(data[0]);
  double t, x, y, z, qx, qy, qz, qw;
  first >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
  EXPECT_DOUBLE_EQ(t, 1.8e9 + 0.5);
  EXPECT_DOUBLE_EQ(x, 1.25);
  EXPECT_DOUBLE_EQ(y, -2);
  EXPECT_EQ(z, 0);
  EXPECT_NEAR(qz, std::sin(M_PI / 4), 1e-6);
  EXPECT_NEAR(qw, std::cos(M_PI / 4), 1e-6);
  EXPECT_NEAR(qx * qx + qy * qy + qz * qz + qw * qw, 1, 1e-6);

  const auto res = TrajectoryDownload("ugv1", &poses,
                                      Get("/api/robots/ugv1/trajectory.tum"));
  EXPECT_EQ(res.result(), http::status::ok);
  EXPECT_NE(res[http::field::content_disposition].find("ugv1-trajectory.tum"),
            std::string::npos);
  const std::vector<mapping::StampedPose> none;
  EXPECT_EQ(TrajectoryDownload("ugv1", &none, Get("/")).result(),
            http::status::not_found);
  EXPECT_NE(
      TrajectoryDownload("ugv1", &none, Get("/")).body().find("no_trajectory"),
      std::string::npos);
  EXPECT_NE(TrajectoryDownload("ghost", nullptr, Get("/"))
                .body()
                .find("unknown_robot"),
            std::string::npos);
}

// What ROS's map_server loads: a binary PGM of the map's size and the YAML
// that names it, with the grid's resolution.
TEST(MapDownloadsTest, TheOccupancyMapIsAMapServerPgmAndYaml) {
  const mapping::OccupancyGrid empty(mapping::OccupancyGridOptions{});
  const auto nothing = OccupancyDownload(empty, true, Get("/"));
  EXPECT_EQ(nothing.result(), http::status::not_found);
  EXPECT_NE(nothing.body().find("empty_map"), std::string::npos);

  const mapping::OccupancyGrid hall = mapping::testing::ScannedHall();
  const auto pgm = OccupancyDownload(hall, true, Get("/"));
  ASSERT_EQ(pgm.result(), http::status::ok) << pgm.body();
  EXPECT_EQ(pgm[http::field::content_type], "image/x-portable-graymap");
  std::istringstream header(pgm.body());
  std::string magic;
  int width = 0, height = 0, maxval = 0;
  header >> magic >> width >> height >> maxval;
  EXPECT_EQ(magic, "P5");
  EXPECT_GT(width, 0);
  EXPECT_GT(height, 0);
  EXPECT_EQ(maxval, 255);
  EXPECT_GE(pgm.body().size(), static_cast<std::size_t>(width * height));

  const auto yaml = OccupancyDownload(hall, false, Get("/"));
  ASSERT_EQ(yaml.result(), http::status::ok);
  EXPECT_NE(yaml.body().find("image: occupancy.pgm"), std::string::npos);
  EXPECT_NE(yaml.body().find("resolution: "), std::string::npos);
}

}  // namespace
}  // namespace canary::server
