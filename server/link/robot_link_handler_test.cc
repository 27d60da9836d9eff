// RobotLinkHandler over real sessions on loopback and a real database: the
// frames a robot sends, as the wire carries them (encoded, then decoded as
// the station decodes them), and what the handler answers and hands on.
#include "server/link/robot_link_handler.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "common/security/token.h"
#include "server/core/testing/quiet_services.h"
#include "server/core/testing/temp_store.h"
#include "server/link/testing/robot_messages.h"
#include "server/link/testing/sent_frames.h"
#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

namespace websocket = boost::beast::websocket;
using testing::RecordingHandler;
using testing::WebSocketPair;

const std::string kToken = "0123456789abcdef0123456789abcdef";

class RobotLinkHandlerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(db_->ProvisionRobot("ugv1", "ugv", security::Sha256Hex(kToken),
                                    clock_.Now(), false));
    Make(RobotLinkOptions{});
  }
  void Make(RobotLinkOptions options) {
    RobotLinkHandler::Handlers h;
    h.odometry = [this](RobotState& r, const robot_link::Envelope& env,
                        const robot_link::Odometry& o, Time) {
      odometry_.push_back({env.seq, o.x_m});
      // What the motion handler does first: the speed check's reference.
      r.last_raw_odometry = RawOdometry{env.stamp, o.x_m, o.y_m, o.yaw_rad};
    };
    h.gas = [this](RobotState& r, const robot_link::Envelope& env,
                   const robot_link::GasReading& g, Time) {
      gas_.push_back(env.seq);
      r.view.gas[g.gas] = GasLatest{g.value, g.unit, env.stamp, {}};
    };
    link_.emplace(options, RobotLinkHandler::Deps{
                               &robots_, &links_, &db_.store(), &health_,
                               &book_, &sensors_, &site_frame_, &commands_,
                               &gas_alarms_, &clock_, "9.9.9",
                               [this](uint64_t id, const std::string& frame) {
                                 sent_.push_back({id, frame});
                               },
                               [](const std::string&) {}, std::move(h)});
  }
  std::unique_ptr<WebSocketPair> Link() {
    auto link = std::make_unique<WebSocketPair>(ChannelKind::kRobot, handler_,
                                                WebSocketLimits{}, "/robot");
    links_.Opened(link->session(), clock_.SteadyNow());
    return link;
  }
  // 'payload' from robot 'robot' as seq 'seq', through the wire format.
  template <class Payload>
  void Send(WebSocketPair& link, const std::string& robot, uint64_t seq,
            Payload payload, double stamp_offset_s = 0) {
    robot_link::FrameFacts facts;
    auto decoded = ::canary::server::testing::AsReceived(
        robot, seq, std::move(payload), clock_.Now(), stamp_offset_s, &facts);
    ASSERT_TRUE(decoded) << decoded.error().message;
    link_->Handle(link.session(), std::move(decoded), facts, clock_.Now());
  }
  void Hello(WebSocketPair& link) {
    robot_link::Hello h;
    h.kind = robot_link::RobotKind::kUgv;
    h.token = kToken;
    h.boot_id = "boot-A";
    h.sensors = {{"mox", "gas", "CH4", "%vol", "mox"}};
    Send(link, "ugv1", 0, h);
  }
  robot_link::Odometry Odometry(double x_m) {
    robot_link::Odometry o;
    o.x_m = x_m;
    return o;
  }
  robot_link::GasReading Gas(const std::string& gas) {
    robot_link::GasReading g;
    g.sensor_id = "mox";
    g.gas = gas;
    g.value = 0.1;
    g.unit = "%vol";
    return g;
  }
  // The "type" of each frame sent to link 'id'.
  std::vector<std::string> SentTo(uint64_t id) const {
    return ::canary::server::testing::FieldOfEach(sent_, id, "type");
  }
  // The error codes sent to link 'id'.
  std::vector<std::string> ErrorsTo(uint64_t id) const {
    return ::canary::server::testing::FieldOfEach(sent_, id, "code");
  }

  ::canary::server::testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  GasAlarms gas_alarms_{std::vector<mapping::GasThresholds>{}, &book_,
                        &db_.store(), &health_};
  GasSensors sensors_;
  SiteFrameService site_frame_{
      SiteFrameOptions{}, ::canary::server::testing::TestSiteFrame(),
      &db_.store(), &clock_, ::canary::server::testing::NoSiteFrameHooks()};
  CommandTracker commands_{CommandTrackerOptions{}, &db_.store(), &clock_,
                           ::canary::server::testing::NoCommandHooks()};
  LinkRegistry links_;
  RobotRegistry robots_;
  std::optional<RobotLinkHandler> link_;
  std::shared_ptr<RecordingHandler> handler_ =
      std::make_shared<RecordingHandler>();
  std::vector<std::pair<uint64_t, double>> odometry_;  // seq, x_m
  std::vector<uint64_t> gas_;                          // seq
  std::vector<std::pair<uint64_t, std::string>> sent_;
};

TEST_F(RobotLinkHandlerTest, MessagesNeedAHelloAndComeOnlyFromTheirOwnRobot) {
  auto link = Link();
  const uint64_t id = link->session()->id();
  Send(*link, "ugv1", 1, Odometry(0));
  EXPECT_EQ(ErrorsTo(id), std::vector<std::string>{"hello_required"});
  Hello(*link);
  EXPECT_EQ(link_->counters().auth_failures, 0u);
  Send(*link, "ugv2", 2, Odometry(0));
  EXPECT_EQ(ErrorsTo(id),
            (std::vector<std::string>{"hello_required", "robot_mismatch"}));
  EXPECT_TRUE(odometry_.empty());
  Send(*link, "ugv1", 2, Odometry(1));
  ASSERT_EQ(odometry_.size(), 1u);
  EXPECT_EQ(odometry_[0].first, 2u);
  EXPECT_EQ(link_->counters().messages_rejected, 2u);
  EXPECT_EQ(link_->rejected_by_code().at("robot_mismatch"), 1u);
  // The hello and the odometry.
  EXPECT_EQ(link_->counters().messages_accepted, 2u);
  const RobotState* robot = robots_.Find("ugv1");
  ASSERT_NE(robot, nullptr);
  // Counted against the robot once the link said who it is.
  EXPECT_EQ(robot->view.rejected_by_code.at("robot_mismatch"), 1u);
  EXPECT_FALSE(robot->view.rejected_by_code.contains("hello_required"));
}

// A recorded command goes to its robot's link as the wire's command frame,
// and only while the robot has one.
TEST_F(RobotLinkHandlerTest, ACommandGoesOnlyToItsRobotsOpenLink) {
  storage::CommandRecord c;
  c.id = 42;
  c.robot = "ugv1";
  c.command = "go_to_pose";
  c.args_json = robot_link::EncodeCommandArgs(
      robot_link::CommandArgs{robot_link::GoToPose{3.5, -1, 0.5}});
  c.created = clock_.Now();
  EXPECT_FALSE(link_->SendCommand(c));  // Never connected.
  auto link = Link();
  const uint64_t id = link->session()->id();
  EXPECT_FALSE(link_->SendCommand(c));  // Connected, but no hello yet.
  Hello(*link);
  ASSERT_TRUE(link_->SendCommand(c));
  EXPECT_EQ(link_->counters().commands_sent, 1u);
  const auto types = SentTo(id);
  ASSERT_FALSE(types.empty());
  EXPECT_EQ(types.back(), "command");
  const auto frame = robot_link::DecodeStationFrame(sent_.back().second);
  ASSERT_TRUE(frame) << frame.error().message;
  const auto* command = std::get_if<robot_link::Command>(&*frame);
  ASSERT_NE(command, nullptr);
  EXPECT_EQ(command->command_id, "42");
  const auto* go = std::get_if<robot_link::GoToPose>(&command->args);
  ASSERT_NE(go, nullptr);
  EXPECT_DOUBLE_EQ(go->x_m, 3.5);
  // Another robot's, or arguments that no longer decode: not sent.
  c.robot = "ugv2";
  EXPECT_FALSE(link_->SendCommand(c));
  c.robot = "ugv1";
  c.args_json = "{\"x_m\": \"far\"}";
  EXPECT_FALSE(link_->SendCommand(c));
  // The link gone: the command waits (core/command_tracker.h).
  c.args_json = "{}";
  c.command = "stop";
  robots_.Unbind(id);
  EXPECT_FALSE(link_->SendCommand(c));
  EXPECT_EQ(link_->counters().commands_sent, 1u);
}

// A resend after a reconnect is dropped quietly; a sequenced message whose
// payload is refused is decided too, so the robot does not resend it.
TEST_F(RobotLinkHandlerTest, EachSeqIsDecidedOnceAcceptedOrRefused) {
  auto link = Link();
  const uint64_t id = link->session()->id();
  Hello(*link);
  Send(*link, "ugv1", 2, Odometry(0));
  Send(*link, "ugv1", 2, Odometry(0));
  EXPECT_EQ(odometry_.size(), 1u);
  EXPECT_EQ(link_->counters().duplicates_dropped, 1u);
  EXPECT_TRUE(ErrorsTo(id).empty());  // Dropped quietly.

  // Seq 3 with a NaN-free but out-of-range payload: the wire's own check.
  const std::string bad =
      R"({"v":1,"type":"odometry","robot":"ugv1","seq":3,"stamp":1800000000.0,)"
      R"("data":{"x_m":"east","y_m":0,"yaw_rad":0}})";
  robot_link::FrameFacts facts;
  auto decoded = robot_link::Decode(bad, &facts);
  ASSERT_FALSE(decoded);
  ASSERT_TRUE(facts.decides_seq);
  link_->Handle(link->session(), std::move(decoded), facts, clock_.Now());
  EXPECT_EQ(ErrorsTo(id).size(), 1u);
  EXPECT_EQ(robots_.Find("ugv1")->seq.decided(), 3u);
  // Its resend: refused again as the duplicate it is, not answered twice.
  decoded = robot_link::Decode(bad, &facts);
  link_->Handle(link->session(), std::move(decoded), facts, clock_.Now());
  EXPECT_EQ(link_->counters().duplicates_dropped, 2u);
  EXPECT_EQ(ErrorsTo(id).size(), 1u);

  // An unreadable frame with a high seq moves nothing.
  decoded = robot_link::Decode(R"({"v":1,"seq":99,"type":)", &facts);
  link_->Handle(link->session(), std::move(decoded), facts, clock_.Now());
  EXPECT_EQ(robots_.Find("ugv1")->seq.decided(), 3u);
  Send(*link, "ugv1", 4, Odometry(0.1));
  EXPECT_EQ(odometry_.size(), 2u);
}

TEST_F(RobotLinkHandlerTest, ImplausibleMotionAndTooManyGasesAreRefused) {
  RobotLinkOptions options;
  options.max_gases_per_robot = 2;
  Make(options);
  auto link = Link();
  const uint64_t id = link->session()->id();
  Hello(*link);
  Send(*link, "ugv1", 2, Odometry(0), 0.0);
  // 100 m in 0.1 s: faster than any robot.
  Send(*link, "ugv1", 3, Odometry(100), 0.1);
  // 2 m in 0.1 s: 20 m/s, a fast UAV, still plausible.
  Send(*link, "ugv1", 4, Odometry(2), 0.1);
  EXPECT_EQ(odometry_.size(), 2u);
  EXPECT_EQ(ErrorsTo(id), std::vector<std::string>{"implausible_motion"});
  EXPECT_EQ(robots_.Find("ugv1")->seq.decided(), 4u);

  Send(*link, "ugv1", 5, Gas("CH4"));
  Send(*link, "ugv1", 6, Gas("CO"));
  Send(*link, "ugv1", 7, Gas("H2S"));
  Send(*link, "ugv1", 8, Gas("CH4"));  // Known gas: still accepted.
  EXPECT_EQ(gas_, (std::vector<uint64_t>{5, 6, 8}));
  EXPECT_EQ(ErrorsTo(id).back(), "too_many_gases");
  EXPECT_NE(sent_.back().second.find("\"seq\":7"), std::string::npos)
      << sent_.back().second;
}

// What is acknowledged is on disk first, and at most one ack per interval.
TEST_F(RobotLinkHandlerTest, AcksArePersistedFirstAndSpaced) {
  auto link = Link();
  const uint64_t id = link->session()->id();
  Hello(*link);
  Send(*link, "ugv1", 2, Odometry(0));
  Send(*link, "ugv1", 3, Odometry(0.1));
  sent_.clear();
  link_->SendAcks();
  ASSERT_EQ(SentTo(id), std::vector<std::string>{"ack"});
  EXPECT_NE(sent_[0].second.find("\"seq\":3"), std::string::npos)
      << sent_[0].second;
  const auto record = db_->FindRobot("ugv1");
  ASSERT_TRUE(record && *record);
  EXPECT_EQ((*record)->last_seq, 3u);

  Send(*link, "ugv1", 4, Odometry(0.2));
  clock_.Advance(std::chrono::milliseconds(50));
  link_->SendAcks();
  EXPECT_EQ(SentTo(id).size(), 1u);  // Too soon after the last.
  clock_.Advance(std::chrono::milliseconds(60));
  link_->SendAcks();
  EXPECT_EQ(SentTo(id).size(), 2u);
  link_->SendAcks();
  EXPECT_EQ(SentTo(id).size(), 2u);  // Nothing new.
}

TEST_F(RobotLinkHandlerTest, TimeSyncsGoOutOnTimeAndSilentLinksAreClosed) {
  auto link = Link(), silent = Link();
  const uint64_t id = link->session()->id();
  Hello(*link);  // Welcome and its time_sync.
  sent_.clear();
  link_->SendTimeSyncs();
  EXPECT_TRUE(SentTo(id).empty());  // The hello's was just sent.
  clock_.Advance(std::chrono::seconds(5));
  link_->SendTimeSyncs();
  EXPECT_EQ(SentTo(id), std::vector<std::string>{"time_sync"});

  clock_.Advance(std::chrono::seconds(6));  // 11 s since both opened.
  link_->CloseSilentLinks();
  testing::ClientRead read;
  do {
    read = silent->Read(std::chrono::seconds(5));
  } while (!read.error);
  EXPECT_EQ(read.error, websocket::error::closed);
  EXPECT_EQ(silent->close_reason().code, websocket::close_code::policy_error);
  EXPECT_TRUE(robots_.Find("ugv1")->connected());  // It said hello.
}

}  // namespace
}  // namespace canary::server
