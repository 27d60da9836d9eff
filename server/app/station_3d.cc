// The station's 3D routes: the OctoMap's voxels and .bt file, the 3D scene
// (tracks, gas readings) and the 3D gas maps. Site3d is thread-safe, so
// these answer on the network thread.
#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <charconv>
#include <cmath>
#include <sstream>
#include <string>

#include "common/logging.h"
#include "common/time.h"
#include "server/api/answer.h"
#include "server/app/station.h"
#include "server/app/views_3d.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace http = boost::beast::http;

namespace {

// A relocalisation moves a robot's SLAM only when it is this sure.
constexpr double kMinConfidenceToApply = 0.5;

// ?max=N in the request target, or fallback.
size_t MaxParameter(std::string_view target, size_t fallback, size_t limit) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return fallback;
  const std::string_view query = target.substr(q + 1);
  const size_t at = query.find("max=");
  if (at == std::string_view::npos) return fallback;
  size_t value = 0;
  const char* first = query.data() + at + 4;
  const auto [end, ec] =
      std::from_chars(first, query.data() + query.size(), value);
  if (ec != std::errc() || end == first) return fallback;
  return std::min(value, limit);
}

}  // namespace

HttpResponse Station::Site3dResponse(const HttpRequest& request,
                                     const ApiCall& call) const {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  switch (call.route->id) {
    case RouteId::kMap3dVoxels: {
      const auto target = request.target();
      const size_t max = MaxParameter(
          std::string_view(target.data(), target.size()), 400000, 400000);
      return JsonResponse(http::status::ok,
                          Dump(VoxelsJson(site3d_->Voxels(max))), v, ka);
    }
    case RouteId::kMap3dOctomap: {
      auto bt = site3d_->OctomapBinary();
      if (!bt) {
        return ErrorResponse(http::status::not_found, bt.error().code,
                             bt.error().message, v, ka);
      }
      return DownloadResponse("application/octet-stream", std::move(*bt),
                              "canary-site.bt", v, ka);
    }
    case RouteId::kScene3d: {
      nlohmann::json scene = SceneJson(site3d_->Scene());
      scene["landmarks"] = LandmarksJson(vision_->Landmarks(20000));
      return JsonResponse(http::status::ok, Dump(scene), v, ka);
    }
    case RouteId::kFeatureMapPly:
    case RouteId::kFeatureMapPcd: {
      if (vision_->landmark_count() == 0) {
        return ErrorResponse(http::status::not_found, "empty_feature_map",
                             "the visual map has no landmarks yet", v, ka);
      }
      std::ostringstream out;
      const bool ply = call.route->id == RouteId::kFeatureMapPly;
      if (ply) {
        vision_->WritePly(out);
      } else {
        vision_->WritePcd(out);
      }
      return DownloadResponse(
          ply ? "application/x-ply" : "application/x-pcd", std::move(out).str(),
          ply ? "canary-landmarks.ply" : "canary-landmarks.pcd", v, ka);
    }
    case RouteId::kGasMap3d: {
      const std::string& gas = call.params[0];
      auto map = site3d_->GasMap(gas);
      if (!map) {
        return ErrorResponse(map.error().code == "unknown_gas"
                                 ? http::status::not_found
                                 : http::status::unprocessable_entity,
                             map.error().code, map.error().message, v, ka);
      }
      // A drawing is written out once, however many dashboards ask.
      std::shared_ptr<const std::string> text;
      {
        MutexLock lock(gas3d_json_mutex_);
        const auto it = gas3d_json_.find(gas);
        if (it != gas3d_json_.end() && it->second.first == *map)
          text = it->second.second;
      }
      if (!text) {
        text = std::make_shared<const std::string>(Dump(GasMap3dJson(**map)));
        MutexLock lock(gas3d_json_mutex_);
        gas3d_json_[gas] = {*map, text};
      }
      return JsonResponse(http::status::ok, *text, v, ka);
    }
    default:
      return ErrorResponse(http::status::not_found, "not_found",
                           "no such 3D route", v, ka);
  }
}

void Station::RelocalizeApi(const HttpRequest& request, const ApiCall& call,
                            std::function<void(HttpResponse)> respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string robot = call.params[0];
  if (!robots_.contains(robot)) {
    return respond(ErrorResponse(http::status::not_found, "unknown_robot",
                                 "no robot " + robot, v, ka));
  }
  const nlohmann::json body =
      request.body().empty()
          ? nlohmann::json::object()
          : nlohmann::json::parse(request.body(), nullptr, false);
  if (body.is_discarded() || !body.is_object() ||
      (body.contains("apply") && !body["apply"].is_boolean())) {
    return respond(
        ErrorResponse(http::status::bad_request, "bad_json",
                      "the body must be {} or {\"apply\": true|false}", v, ka));
  }
  const bool apply = body.value("apply", false);
  const Actor actor = call.actor();
  const bool queued = vision_->Relocalize(robot, [this, v, ka, respond, apply,
                                                  actor](
                                                     Result<Relocalization> r) {
    // Back on the pipeline thread to answer.
    boost::asio::post(pipeline_, [this, v, ka, respond, apply, actor,
                                  r = std::move(r)] {
      AnswerOrFail("relocalize answer", v, respond, [&] {
        if (!r) {
          const bool missing = r.error().code == "no_stereo_frame" ||
                               r.error().code == "empty_feature_map";
          const bool stopping = r.error().code == "stopping";
          return respond(
              ErrorResponse(missing    ? http::status::conflict
                            : stopping ? http::status::service_unavailable
                                       : http::status::unprocessable_entity,
                            r.error().code, r.error().message, v, ka));
        }
        auto pose_json = [](const Eigen::Isometry3d& t) {
          const double yaw = std::atan2(t.linear()(1, 0), t.linear()(0, 0));
          return nlohmann::json{
              {"x_m", std::round(t.translation().x() * 1000) / 1000},
              {"y_m", std::round(t.translation().y() * 1000) / 1000},
              {"z_m", std::round(t.translation().z() * 1000) / 1000},
              {"yaw_rad", std::round(yaw * 10000) / 10000}};
        };
        const Eigen::Isometry3d& seen = r->site_T_base;
        const Eigen::Isometry3d& believed = r->believed_site_T_base;
        const double difference_m =
            (seen.translation() - believed.translation()).norm();
        const double difference_deg =
            Eigen::AngleAxisd(seen.linear().transpose() * believed.linear())
                .angle() *
            180 / M_PI;
        const auto& l = r->localization;
        counters_.visual_relocalizations++;
        // Applied: the robot's laser SLAM starts again in its map, searched
        // for around the visual pose carried forward to now by odometry.
        std::string applied = "not asked";
        if (apply) {
          const RobotState* target = robots_.Find(r->robot);
          const double yaw =
              std::atan2(seen.linear()(1, 0), seen.linear()(0, 0));
          if (l.confidence < kMinConfidenceToApply || l.inliers < 20) {
            applied = "refused: confidence under 0.5 or under 20 inliers";
          } else if (!slam_ || target == nullptr ||
                     target->view.kind != robot_link::RobotKind::kUgv ||
                     !target->track.has_odometry()) {
            applied = "refused: the robot has no laser SLAM to correct";
          } else if (const auto at_frame =
                         OdometryPoseAt(*target, FromUnixSeconds(r->frame_t_s));
                     !at_frame) {
            applied = "refused: no odometry at the frame's time";
          } else {
            const Pose3& now = target->track.latest_odometry();
            const mapping::Pose2D moved =
                mapping::Compose(mapping::Inverse({at_frame->x_m, at_frame->y_m,
                                                   at_frame->yaw_rad}),
                                 {now.x_m, now.y_m, now.yaw_rad});
            const mapping::Pose2D hint = mapping::Compose(
                {seen.translation().x(), seen.translation().y(), yaw}, moved);
            slam_->Reset(r->robot, hint);
            applied = "applied";
            auth_->Audit(actor, "command", r->robot, "ok",
                         "relocalize from the visual map", Now());
            CANARY_LOG(Info) << "robot " << r->robot
                             << ": SLAM restarted at the visual pose ("
                             << hint.x_m << ", " << hint.y_m << ")";
          }
        }
        respond(JsonResponse(
            http::status::ok,
            Dump({{"robot", r->robot},
                  {"frame", "site"},
                  {"visual_pose", pose_json(seen)},
                  {"station_pose", pose_json(believed)},
                  {"difference_m", std::round(difference_m * 1000) / 1000},
                  {"difference_deg", std::round(difference_deg * 100) / 100},
                  {"matches", l.matches},
                  {"inliers", l.inliers},
                  {"rms_m", std::round(l.rms_m * 1000) / 1000},
                  {"confidence", std::round(l.confidence * 1000) / 1000},
                  {"landmarks", r->landmarks},
                  {"search", r->global_search ? "global" : "near_pose"},
                  {"applied", applied},
                  {"frame_stamp", r->frame_t_s}}),
            v, ka));
      });
    });
  });
  if (!queued) {
    respond(ErrorResponse(http::status::service_unavailable, "busy",
                          "relocalisations are queued already, or the "
                          "station is stopping; try again",
                          v, ka));
  }
}

}  // namespace canary::server
