// Both WebSocket endpoints, /robot and /live, on the network threads: each
// upgrade admitted (api/api_gate.h: path, origin, session, a robot's limits
// before its hello) and counted against the links' limits
// (link/link_registry.h), sessions opened and closed, and every robot frame
// decoded here, where it costs the pipeline nothing, then handed to the
// pipeline thread, where link/robot_link_handler.h takes it. Scans, the
// pipeline's costly work, are shed oldest first when too many wait.
#ifndef CANARY_SERVER_APP_WEBSOCKET_ENDPOINTS_H_
#define CANARY_SERVER_APP_WEBSOCKET_ENDPOINTS_H_

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <memory>
#include <string>

#include "robot-link/protocol/codec.h"
#include "server/auth/auth_service.h"
#include "server/link/link_registry.h"
#include "server/link/robot_link_handler.h"
#include "server/link/robot_registry.h"
#include "server/live/live_feed.h"
#include "server/live/live_publisher.h"
#include "server/net/http_session.h"
#include "server/net/websocket_session.h"

namespace canary::server {

class TrafficCapture;

class WebSocketEndpoints : public WebSocketHandler {
 public:
  // Everything outlives the endpoints. 'links', 'auth' and 'capture' are
  // thread-safe; the robots, the dashboards, the publisher and the link
  // handler are used on the 'pipeline' thread only.
  struct Deps {
    AuthService* auth = nullptr;
    bool tls = false;  // The port serves TLS (robot links must use it).
    LinkRegistry* links = nullptr;
    boost::asio::io_context* pipeline = nullptr;
    const std::atomic<bool>* shutting_down = nullptr;
    TrafficCapture* capture = nullptr;  // Null: no capture.
    RobotRegistry* robots = nullptr;
    LiveFeed* live = nullptr;
    LivePublisher* publisher = nullptr;
    RobotLinkHandler* link = nullptr;
  };
  explicit WebSocketEndpoints(Deps deps) : deps_(deps) {}

  // Network thread. An upgrade admitted and within the limits becomes a
  // session held by 'self' (these endpoints, sharing their owner's life);
  // any other is answered with its refusal (401, 403, 503) and closed.
  void HandleUpgrade(std::shared_ptr<WebSocketHandler> self, AnyStream&& stream,
                     HttpRequest request);

  // WebSocketHandler (network threads).
  void OnOpen(const std::shared_ptr<WebSocketSession>& session) override;
  void OnText(const std::shared_ptr<WebSocketSession>& session,
              std::string text) override;
  void OnBinary(const std::shared_ptr<WebSocketSession>& session,
                std::string bytes) override;
  void OnClosed(uint64_t session_id, ChannelKind kind) override;

  // Pipeline thread: closes the dashboards whose login session ended at
  // 'now' (logout, expiry, account disabled or changed).
  void CloseEndedDashboards(Time now);

  // Pipeline thread, while a scan's handler runs: whether that scan is to
  // be shed (too many newer ones wait behind it).
  bool shed_this_scan() const { return shed_this_scan_; }

 private:
  void PostRobotFrame(const std::shared_ptr<WebSocketSession>& session,
                      Result<robot_link::RobotMessage> decoded,
                      robot_link::FrameFacts facts, Time received,
                      bool is_scan);

  const Deps deps_;
  std::atomic<int> queued_scans_{0};  // Posted to the pipeline, not yet run.
  bool shed_this_scan_ = false;       // Pipeline thread: the scan's fate.
};

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_WEBSOCKET_ENDPOINTS_H_
