#include "server/api/site_3d_api.h"

#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "server/views/json_views.h"
#include "server/views/views_3d.h"

namespace canary::server {

namespace http = boost::beast::http;

namespace {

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

HttpResponse Site3dApi::Get(const HttpRequest& request,
                            const ApiCall& call) const {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  switch (call.route->id) {
    case RouteId::kMap3dVoxels: {
      const auto target = request.target();
      const size_t max = MaxParameter(
          std::string_view(target.data(), target.size()), 400000, 400000);
      return JsonResponse(http::status::ok,
                          Dump(VoxelsJson(deps_.site3d->Voxels(max))), v, ka);
    }
    case RouteId::kMap3dOctomap: {
      auto bt = deps_.site3d->OctomapBinary();
      if (!bt) {
        return ErrorResponse(http::status::not_found, bt.error().code,
                             bt.error().message, v, ka);
      }
      return DownloadResponse("application/octet-stream", std::move(*bt),
                              "canary-site.bt", v, ka);
    }
    case RouteId::kScene3d: {
      nlohmann::json scene = SceneJson(deps_.site3d->Scene());
      scene["landmarks"] = LandmarksJson(deps_.vision->Landmarks(20000));
      return JsonResponse(http::status::ok, Dump(scene), v, ka);
    }
    case RouteId::kFeatureMapPly:
    case RouteId::kFeatureMapPcd: {
      if (deps_.vision->landmark_count() == 0) {
        return ErrorResponse(http::status::not_found, "empty_feature_map",
                             "the visual map has no landmarks yet", v, ka);
      }
      std::ostringstream out;
      const bool ply = call.route->id == RouteId::kFeatureMapPly;
      if (ply) {
        deps_.vision->WritePly(out);
      } else {
        deps_.vision->WritePcd(out);
      }
      return DownloadResponse(
          ply ? "application/x-ply" : "application/x-pcd", std::move(out).str(),
          ply ? "canary-landmarks.ply" : "canary-landmarks.pcd", v, ka);
    }
    case RouteId::kGasMap3d: {
      const std::string& gas = call.params[0];
      auto map = deps_.site3d->GasMap(gas);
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

void Site3dApi::Relocalize(const HttpRequest& request, const ApiCall& call,
                           Respond respond) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string robot = call.params[0];
  if (!deps_.robot_known(robot)) {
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
  const bool queued = deps_.vision->Relocalize(
      robot, [this, v, ka, respond, apply, actor](Result<Relocalization> r) {
        // Back on the pipeline thread to answer.
        boost::asio::post(*deps_.pipeline, [this, v, ka, respond, apply, actor,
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
            relocalizations_++;
            // Applied: the robot's laser SLAM starts again in its map,
            // searched for around the visual pose carried forward to now by
            // odometry.
            std::string applied = "not asked";
            if (apply) {
              const double yaw =
                  std::atan2(seen.linear()(1, 0), seen.linear()(0, 0));
              if (l.confidence < kMinConfidenceToApply ||
                  l.inliers < kMinInliersToApply) {
                applied = "refused: confidence under 0.5 or under 20 inliers";
              } else {
                applied = deps_.apply(
                    r->robot,
                    {seen.translation().x(), seen.translation().y(), yaw},
                    r->frame_t_s);
                if (applied == "applied") {
                  deps_.auth->Audit(actor, "command", r->robot, "ok",
                                    "relocalize from the visual map",
                                    deps_.clock->Now());
                }
              }
            }
            respond(JsonResponse(
                http::status::ok,
                Dump(
                    {{"robot", r->robot},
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
