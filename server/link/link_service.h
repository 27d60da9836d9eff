// The robot link's pipeline side assembled: the robots of the run, where
// each is and was, its gas messages on their way to the gas pipeline, the
// site's maps from its scans, clouds and stereo frames, and the handler
// every frame goes through, each message type to its service. The station
// makes one; the /robot endpoint (app/websocket_endpoints.h) hands it the
// decoded frames. Pipeline thread, except the services' counters.
#ifndef CANARY_SERVER_LINK_LINK_SERVICE_H_
#define CANARY_SERVER_LINK_LINK_SERVICE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "server/core/clock.h"
#include "server/core/core_services.h"
#include "server/core/display.h"
#include "server/link/gas_link.h"
#include "server/link/link_registry.h"
#include "server/link/robot_link_handler.h"
#include "server/link/robot_motion.h"
#include "server/link/robot_registry.h"
#include "server/link/site_mapping.h"
#include "server/workers/site_3d.h"
#include "server/workers/slam_worker.h"
#include "server/workers/vision_worker.h"

namespace canary::server {

struct LinkServiceOptions {
  RobotMotionOptions motion;
  SiteMappingOptions mapping;
  RobotLinkOptions link;
  std::string version;  // The station's, in the welcome.
};

struct LinkService {
  struct Deps {
    CoreServices* core = nullptr;
    LinkRegistry* links = nullptr;
    const Clock* clock = nullptr;
    Site3d* site3d = nullptr;  // Poses, clouds and gas in 3D.
    VisionWorker* vision = nullptr;
    // Alarms SLAM moved (may be null: not shown).
    Display* display = nullptr;
    // Every frame sent to a robot, before it goes; may be empty.
    std::function<void(uint64_t session_id, const std::string& frame)> sending;
    // Whether the scan being handled should be shed (the pipeline is too
    // far behind); may be empty: never.
    std::function<bool()> shed_scan;
  };

  // Everything in 'deps' outlives the service.
  LinkService(LinkServiceOptions options, Deps deps);
  LinkService(const LinkService&) = delete;
  LinkService& operator=(const LinkService&) = delete;

  // Laser SLAM for the ground robots' scans, off until this is called:
  // once, before the first scan. Its updates are applied on 'later' turns
  // of the pipeline.
  void StartSlam(const SlamWorkerOptions& options,
                 std::function<void(std::function<void()>)> later);
  // Any thread but the pipeline's: no SLAM update is posted after this.
  void StopSlam() {
    if (slam) slam->Stop();
  }

  const Deps deps;
  RobotRegistry robots;  // At most 64.
  RobotMotion motion;
  GasLink gas;
  SiteMapping mapping;  // The site map; SLAM's updates.
  RobotLinkHandler handler;
  std::unique_ptr<SlamWorker> slam;  // Null: SLAM off.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_LINK_LINK_SERVICE_H_
