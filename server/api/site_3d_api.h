// The 3D routes (docs/api.md: /api/map3d/*, /api/feature_map.*): the
// OctoMap's voxels and .bt file, the 3D scene (tracks, gas readings, the
// visual map's landmarks), the 3D gas maps, the feature map as PLY or PCD;
// and POST /api/robots/{id}/relocalize, which matches the robot's latest
// stereo frame against the visual map. The 3D and vision workers are
// thread-safe, so the routes answer on any thread; a relocalisation
// answers on the pipeline thread once the vision worker has matched.
#ifndef CANARY_SERVER_API_SITE_3D_API_H_
#define CANARY_SERVER_API_SITE_3D_API_H_

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "common/mutex.h"
#include "common/thread_annotations.h"
#include "mapping/sensor/pose_2d.h"
#include "server/api/answer.h"
#include "server/api/api_call.h"
#include "server/auth/auth_service.h"
#include "server/core/clock.h"
#include "server/net/http_message.h"
#include "server/workers/site_3d.h"
#include "server/workers/vision_worker.h"

namespace canary::server {

class Site3dApi {
 public:
  struct Deps {
    Site3d* site3d = nullptr;  // Its gas maps are drawn on demand.
    VisionWorker* vision = nullptr;
    AuthService* auth = nullptr;  // An applied relocalisation is audited.
    const Clock* clock = nullptr;
    // Where relocalisations are answered (the robots' state lives there).
    boost::asio::io_context* pipeline = nullptr;
    // Pipeline thread: whether the robot is known this run.
    std::function<bool(const std::string& robot)> robot_known;
    // Pipeline thread: the robot's laser SLAM restarted around 'seen' (site
    // frame), the visual pose of its frame stamped frame_t_s: "applied" or
    // why it was refused.
    std::function<std::string(const std::string& robot,
                              const mapping::Pose2D& seen, double frame_t_s)>
        apply;
  };
  // A relocalisation moves a robot's SLAM only when it is this sure, with
  // this many inliers.
  static constexpr double kMinConfidenceToApply = 0.5;
  static constexpr int kMinInliersToApply = 20;

  // Everything in 'deps' outlives the API.
  explicit Site3dApi(Deps deps) : deps_(std::move(deps)) {}

  // One of the GET routes; any thread. Cost: the voxels or the drawing's
  // JSON (a 3D gas map's is written once per drawing, however many ask).
  HttpResponse Get(const HttpRequest& request, const ApiCall& call) const;
  // POST /api/robots/{id}/relocalize, body {} or {"apply": bool}; pipeline
  // thread, answered later through 'respond' (503 when relocalisations are
  // queued already).
  void Relocalize(const HttpRequest& request, const ApiCall& call,
                  Respond respond);

  uint64_t relocalizations() const { return relocalizations_.load(); }

 private:
  const Deps deps_;
  std::atomic<uint64_t> relocalizations_{0};
  // The newest 3D gas map drawing per gas and its JSON text.
  mutable Mutex gas3d_json_mutex_;
  mutable std::map<std::string,
                   std::pair<std::shared_ptr<const GasMap3dDrawing>,
                             std::shared_ptr<const std::string>>>
      gas3d_json_ CANARY_GUARDED_BY(gas3d_json_mutex_);
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_SITE_3D_API_H_
