// The maps and trajectories an operator takes away: the site's occupancy
// map as ROS map_server's PGM and YAML (GET /api/map/occupancy.pgm, .yaml),
// and a robot's SLAM trajectory in the TUM RGB-D benchmark's format (GET
// /api/robots/{id}/trajectory.tum), for other tools and for scoring.
// Pipeline thread (the grid and the trajectories live there).
#ifndef CANARY_SERVER_API_MAP_DOWNLOADS_H_
#define CANARY_SERVER_API_MAP_DOWNLOADS_H_

#include <string>
#include <vector>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/grid/occupancy_grid.h"
#include "server/net/http_message.h"

namespace canary::server {

// "timestamp tx ty tz qx qy qz qw" per line after two comment lines: Unix
// seconds of the robot's clock (as in its own logs, so it lines up with
// them and with any ground truth it records), metres, the yaw as a
// quaternion about z. O(poses).
std::string TumTrajectory(const std::vector<mapping::StampedPose>& poses);

// The occupancy map as occupancy.pgm ('pgm') or occupancy.yaml: 404
// "empty_map" before anything is mapped, 422 when it cannot be rendered.
// Cost: the grid's known cells.
HttpResponse OccupancyDownload(const mapping::OccupancyGrid& grid, bool pgm,
                               const HttpRequest& request);

// 'robot''s trajectory as ROBOT-trajectory.tum; 'poses' null: 404
// "unknown_robot"; empty: 404 "no_trajectory" (its SLAM has not run yet).
HttpResponse TrajectoryDownload(const std::string& robot,
                                const std::vector<mapping::StampedPose>* poses,
                                const HttpRequest& request);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_MAP_DOWNLOADS_H_
