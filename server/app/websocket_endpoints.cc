// The network threads' side of both WebSocket endpoints
// (server/app/websocket_endpoints.h).
#include "server/app/websocket_endpoints.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <memory>

#include "common/logging.h"
#include "robot-link/protocol/codec.h"
#include "server/api/api_gate.h"
#include "server/app/traffic_capture.h"
#include "server/core/wall_clock.h"

namespace canary::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;

namespace {

// Scans queued for the pipeline beyond which older ones are shed (~20 ms of
// mapping work at 300 us a scan).
constexpr int kMaxQueuedScans = 64;

// Answers an upgrade request with 'response' instead, then closes.
void RefuseUpgrade(AnyStream&& any, HttpResponse response) {
  SetSecurityHeaders(response, any.is_tls());
  auto res = std::make_shared<HttpResponse>(std::move(response));
  auto stream = std::make_shared<AnyStream>(std::move(any));
  stream->next_layer().expires_after(std::chrono::seconds(10));
  http::async_write(*stream, *res,
                    [stream, res](beast::error_code, std::size_t) {
                      beast::error_code ec;
                      stream->next_layer().socket().shutdown(
                          net::ip::tcp::socket::shutdown_send, ec);
                    });
}

}  // namespace

void WebSocketEndpoints::HandleUpgrade(std::shared_ptr<WebSocketHandler> self,
                                       AnyStream&& socket,
                                       HttpRequest request) {
  auto admitted = AdmitUpgrade(request, *deps_.auth, deps_.tls, Now());
  if (auto* refusal = std::get_if<HttpResponse>(&admitted)) {
    return RefuseUpgrade(std::move(socket), std::move(*refusal));
  }
  const UpgradeAdmission& upgrade = std::get<UpgradeAdmission>(admitted);
  const std::string refusal = deps_.links->Refusal(
      socket.RemoteAddress(), upgrade.kind, std::chrono::steady_clock::now());
  if (!refusal.empty()) {
    CANARY_LOG(Warning) << "WebSocket refused: " << refusal;
    return RefuseUpgrade(
        std::move(socket),
        ErrorResponse(http::status::service_unavailable, "too_many_connections",
                      refusal, request.version(), false));
  }
  // Dropping the socket refuses the upgrade.
  if (deps_.shutting_down->load()) return;
  auto session = std::make_shared<WebSocketSession>(
      std::move(socket), upgrade.kind, std::move(self), upgrade.limits);
  if (upgrade.viewer) session->set_principal(upgrade.viewer->session_sha256);
  session->Run(std::move(request));
}

void WebSocketEndpoints::OnOpen(
    const std::shared_ptr<WebSocketSession>& session) {
  for (const auto& displaced :
       deps_.links->Opened(session, std::chrono::steady_clock::now())) {
    CANARY_LOG(Warning) << "closing robot link from " << displaced->remote()
                        << " (session " << displaced->id()
                        << "): no hello yet, and every waiting place is taken";
    displaced->Close(websocket::close_code::try_again_later,
                     "too many links waiting for their hello");
  }
  // A robot link is named once it says hello: token guessing must not
  // write a line per try.
  internal::LogMessage(session->kind() == ChannelKind::kRobot ? LogLevel::kDebug
                                                              : LogLevel::kInfo)
          .stream()
      << (session->kind() == ChannelKind::kRobot ? "robot link" : "dashboard")
      << " connected from " << session->remote() << " (session "
      << session->id() << ")";
  if (deps_.shutting_down->load()) {
    // Finished its handshake after the goodbyes went out.
    session->Close(websocket::close_code::going_away, "station shutting down");
    return;
  }
  if (session->kind() == ChannelKind::kLive) {
    net::post(*deps_.pipeline, [this, session] {
      deps_.live->Add(session);
      deps_.publisher->SendSnapshot(session);
    });
  }
}

void WebSocketEndpoints::OnClosed(uint64_t session_id, ChannelKind kind) {
  deps_.links->Closed(session_id);
  net::post(*deps_.pipeline, [this, session_id, kind] {
    if (kind == ChannelKind::kLive) {
      deps_.live->Remove(session_id);
      CANARY_LOG(Info) << "dashboard disconnected (session " << session_id
                       << ")";
      return;
    }
    RobotState* robot = deps_.robots->Unbind(session_id);
    if (robot == nullptr) {
      CANARY_LOG(Debug) << "robot link closed (session " << session_id
                        << "; it had not said hello or had been replaced)";
      return;
    }
    CANARY_LOG(Info) << "robot " << robot->view.id << " disconnected";
  });
}

void WebSocketEndpoints::OnText(
    const std::shared_ptr<WebSocketSession>& session, std::string text) {
  const Time received = Now();
  if (session->kind() == ChannelKind::kLive) {
    session->MessageDone();  // v0 dashboards only listen.
    return;
  }
  if (deps_.capture)  // Redacts.
    deps_.capture->RecordText(true, session->id(), text);
  // Decoding is pure and cheap next to the network work; do it here, keep the
  // pipeline for state.
  robot_link::FrameFacts facts;
  auto decoded = robot_link::Decode(text, &facts);
  const bool is_scan =
      decoded &&
      std::holds_alternative<robot_link::LaserScanMessage>(decoded->payload);
  if (is_scan) queued_scans_++;
  PostRobotFrame(session, std::move(decoded), std::move(facts), received,
                 is_scan);
}

void WebSocketEndpoints::OnBinary(
    const std::shared_ptr<WebSocketSession>& session, std::string bytes) {
  const Time received = Now();
  if (session->kind() == ChannelKind::kLive) {
    session->MessageDone();
    return;
  }
  if (deps_.capture) deps_.capture->RecordBinary(session->id(), bytes);
  robot_link::FrameFacts facts;
  auto decoded = robot_link::DecodeBinary(bytes, &facts);
  PostRobotFrame(session, std::move(decoded), std::move(facts), received,
                 false);
}

void WebSocketEndpoints::PostRobotFrame(
    const std::shared_ptr<WebSocketSession>& session,
    Result<robot_link::RobotMessage> decoded, robot_link::FrameFacts facts,
    Time received, bool is_scan) {
  net::post(*deps_.pipeline,
            [this, session, decoded = std::move(decoded),
             facts = std::move(facts), received, is_scan]() mutable {
              // Scans are the pipeline's costly work. With many queued behind
              // this one it is stale before it is mapped: shed it, so the newer
              // scans and every gas reading behind them do not wait (newest
              // replaces oldest).
              shed_this_scan_ = is_scan && --queued_scans_ >= kMaxQueuedScans;
              // MessageDone() answered even if the handler throws, so that the
              // link's read backpressure cannot stall for good.
              struct Done {
                std::shared_ptr<WebSocketSession> session;
                ~Done() { session->MessageDone(); }
              } done{session};
              deps_.link->Handle(session, std::move(decoded), facts, received);
            });
}

void WebSocketEndpoints::CloseEndedDashboards(Time now) {
  for (const auto& s : deps_.live->Sessions()) {
    if (!deps_.auth->SessionValid(s->principal(), now)) {
      CANARY_LOG(Info) << "dashboard " << s->remote()
                       << ": its login session ended; closing";
      s->Close(websocket::close_code::policy_error, "session ended");
    }
  }
}

}  // namespace canary::server
