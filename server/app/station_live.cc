// Station, its ticks' output: acks and robots at 10 Hz, tiles at 2 Hz
// (server/live/live_publisher.h sends them), the stats and the /api/health
// body (server/app/health.h).

#include <boost/beast/http.hpp>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"
#include "server/app/station.h"
#include "server/core/wall_clock.h"
#include "server/views/views_3d.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using Json = nlohmann::json;
using robot_link::RobotKind;

void Station::CloseEndedDashboardSessions() {
  const Time now = Now();
  for (const auto& s : live_.Sessions()) {
    if (!auth_->SessionValid(s->principal(), now)) {
      CANARY_LOG(Info) << "dashboard " << s->remote()
                       << ": its login session ended; closing";
      s->Close(websocket::close_code::policy_error, "session ended");
    }
  }
}

void Station::FlushRobots() {
  core_->alarms.RetryUnstored();
  link_->handler.SendAcks();
  publisher_->FlushRobots();
}

void Station::FlushTiles() {
  if (publisher_->FlushTiles()) ++site_map_version_;
  // The planner gets a copy now and then (workers/planning_worker.h).
  if (planning_) {
    planning_->OfferMap(link_->mapping.grid(), site_map_version_,
                        clock_.SteadyNow());
  }
}

void Station::BroadcastStats() {
  counters_.live_frames_dropped = live_.dropped_frames();
  publisher_->BroadcastStats(HealthJson());
}

Json Station::HealthJson() const {
  HealthSources h;
  h.station = &counters_;
  h.link = &link_->handler.counters();
  h.sensor_record_reloads = core_->sensor_record_reloads();
  h.motion = &link_->motion.counters();
  h.mapping = &link_->mapping.counters();
  h.storage = &core_->health;
  h.alarms = &core_->alarms;
  h.gas_alarms = &core_->gas_alarms;
  h.gas = &core_->gas;
  h.sensors = &core_->gas_sensors;
  h.readings = &core_->readings;
  h.site_frame = &core_->site_frame;
  h.api = &api_->counters();
  h.missions = &*missions_;
  h.planning = planning_.get();
  h.planner = config_.missions.planner;
  h.slam = slam_.get();
  h.grid = &link_->mapping.grid();
  h.auth = auth_.get();
  h.connection_limit = connection_limit_.get();
  h.http = http_counters_.get();
  h.site3d = site3d_->Health();
  h.vision = vision_->Health();
  for (const auto& [id, r] : link_->robots) {
    if (r.view.connected) h.connected_robots.push_back(id);
  }
  h.rejected_by_code = link_->handler.rejected_by_code();
  h.live_clients = live_.size();
  h.uptime_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_)
          .count();
  return server::HealthJson(h);
}

}  // namespace canary::server
