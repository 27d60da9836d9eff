#include "server/api/map_downloads.h"

#include <boost/beast/http.hpp>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "mapping/grid/map_export.h"

namespace canary::server {

namespace http = boost::beast::http;

std::string TumTrajectory(const std::vector<mapping::StampedPose>& poses) {
  std::ostringstream out;
  out << "# canary SLAM trajectory: site frame, metres; timestamps from the "
         "robot's clock\n# timestamp tx ty tz qx qy qz qw\n";
  out << std::fixed;
  for (const auto& p : poses) {
    out << std::setprecision(6) << p.t_s << " " << std::setprecision(4)
        << p.pose.x_m << " " << p.pose.y_m << " 0 0 0 " << std::setprecision(6)
        << std::sin(p.pose.yaw_rad / 2) << " " << std::cos(p.pose.yaw_rad / 2)
        << "\n";
  }
  return std::move(out).str();
}

HttpResponse OccupancyDownload(const mapping::OccupancyGrid& grid, bool pgm,
                               const HttpRequest& request) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  auto image = mapping::RenderMapServerImage(grid);
  if (!image) {
    return ErrorResponse(image.error().code == "empty_map"
                             ? http::status::not_found
                             : http::status::unprocessable_entity,
                         image.error().code, image.error().message, v, ka);
  }
  std::ostringstream out;
  if (pgm) {
    mapping::WritePgm(*image, out);
    return DownloadResponse("image/x-portable-graymap", std::move(out).str(),
                            "occupancy.pgm", v, ka);
  }
  mapping::WriteMapServerYaml(*image, "occupancy.pgm", out);
  return DownloadResponse("application/yaml", std::move(out).str(),
                          "occupancy.yaml", v, ka);
}

HttpResponse TrajectoryDownload(const std::string& robot,
                                const std::vector<mapping::StampedPose>* poses,
                                const HttpRequest& request) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  if (poses == nullptr) {
    return ErrorResponse(http::status::not_found, "unknown_robot",
                         "no robot " + robot, v, ka);
  }
  if (poses->empty()) {
    return ErrorResponse(http::status::not_found, "no_trajectory",
                         "robot " + robot + " has no SLAM trajectory yet", v,
                         ka);
  }
  return DownloadResponse("text/plain; charset=utf-8", TumTrajectory(*poses),
                          robot + "-trajectory.tum", v, ka);
}

}  // namespace canary::server
