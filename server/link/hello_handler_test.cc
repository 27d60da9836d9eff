// HelloHandler over real sessions on loopback and a real database: what a
// robot's hello does to the registry, the links and the records.
#include "server/link/hello_handler.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "common/security/token.h"
#include "server/core/testing/quiet_services.h"
#include "server/core/testing/temp_store.h"
#include "server/link/testing/sent_frames.h"
#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

namespace websocket = boost::beast::websocket;
using testing::RecordingHandler;
using testing::WebSocketPair;

const std::string kUgvToken = "0123456789abcdef0123456789abcdef";
const std::string kUavToken = "fedcba9876543210fedcba9876543210";

class HelloHandlerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(db_->ProvisionRobot(
        "ugv1", "ugv", security::Sha256Hex(kUgvToken), clock_.Now(), false));
    ASSERT_TRUE(db_->ProvisionRobot(
        "uav1", "uav", security::Sha256Hex(kUavToken), clock_.Now(), false));
    Make(64);
  }
  void Make(std::size_t max_robots) {
    robots_.emplace(max_robots);
    hello_.emplace(HelloHandler::Deps{
        &*robots_, &links_, &db_.store(), &health_, &book_, &sensors_,
        &site_frame_, &commands_, &clock_, "9.9.9", &auth_failures_, &accepted_,
        [this](const std::shared_ptr<WebSocketSession>& s, const Error& e,
               std::optional<uint64_t> seq) {
          refused_.push_back({s->id(), e.code, seq});
        },
        [this](const std::shared_ptr<WebSocketSession>& s, std::string frame) {
          sent_.push_back({s->id(), std::move(frame)});
        },
        [this](const std::string& robot) { new_boots_.push_back(robot); }});
  }
  std::unique_ptr<WebSocketPair> Link() {
    auto link = std::make_unique<WebSocketPair>(ChannelKind::kRobot, handler_,
                                                WebSocketLimits{}, "/robot");
    links_.Opened(link->session(), clock_.SteadyNow());
    return link;
  }
  void Say(WebSocketPair& link, const std::string& robot,
           const std::string& token, const std::string& boot = "boot-A",
           robot_link::RobotKind kind = robot_link::RobotKind::kUgv) {
    robot_link::Hello h;
    h.kind = kind;
    h.token = token;
    h.boot_id = boot;
    h.sensors = {{"mox", "gas", "CH4", "%vol", "mox"}};
    robot_link::RobotMessage m;
    m.envelope.type = "hello";
    m.envelope.robot = robot;
    m.envelope.seq = 1;
    m.envelope.stamp = clock_.Now();
    m.payload = h;
    hello_->Handle(link.session(), m, clock_.Now());
  }
  // The "type" of each frame sent to link 'id'.
  std::vector<std::string> SentTo(uint64_t id) const {
    return ::canary::server::testing::FieldOfEach(sent_, id, "type");
  }

  struct Refusal {
    uint64_t session;
    std::string code;
    std::optional<uint64_t> seq;
  };
  ::canary::server::testing::TempStore db_;
  ManualClock clock_;
  StorageHealth health_{"station.db", &clock_};
  AlarmBook book_{AlarmBookOptions{}, &db_.store(), &health_,
                  AlarmBook::Hooks{nullptr, nullptr}};
  GasSensors sensors_;
  SiteFrameService site_frame_{
      SiteFrameOptions{}, ::canary::server::testing::TestSiteFrame(),
      &db_.store(), &clock_, ::canary::server::testing::NoSiteFrameHooks()};
  CommandTracker commands_{CommandTrackerOptions{}, &db_.store(), &clock_,
                           ::canary::server::testing::NoCommandHooks()};
  LinkRegistry links_;
  std::optional<RobotRegistry> robots_;
  std::optional<HelloHandler> hello_;
  std::shared_ptr<RecordingHandler> handler_ =
      std::make_shared<RecordingHandler>();
  std::atomic<uint64_t> auth_failures_{0}, accepted_{0};
  std::vector<Refusal> refused_;
  std::vector<std::pair<uint64_t, std::string>> sent_;
  std::vector<std::string> new_boots_;
};

TEST_F(HelloHandlerTest, AProvisionedRobotIsWelcomedAndRecorded) {
  auto link = Link();
  Say(*link, "ugv1", kUgvToken);
  EXPECT_TRUE(refused_.empty());
  EXPECT_EQ(SentTo(link->session()->id()),
            (std::vector<std::string>{"welcome", "time_sync"}));
  EXPECT_NE(sent_[0].second.find("\"version\":\"9.9.9\""), std::string::npos);
  RobotState* robot = robots_->Find("ugv1");
  ASSERT_NE(robot, nullptr);
  EXPECT_TRUE(robot->connected());
  EXPECT_EQ(robot->boot_id, "boot-A");
  EXPECT_EQ(robot->view.declared_sensors.size(), 1u);
  EXPECT_EQ(robots_->OfSession(link->session()->id()), robot);
  EXPECT_EQ(accepted_, 1u);
  EXPECT_EQ(new_boots_, std::vector<std::string>{"ugv1"});
  const auto record = db_->FindRobot("ugv1");
  ASSERT_TRUE(record && *record);
  EXPECT_EQ((*record)->boot_id, "boot-A");
}

// The robot learns only that authentication failed; its link is closed
// with a policy error and nothing of it is kept.
TEST_F(HelloHandlerTest, AWrongTokenOrKindIsRefusedAndClosed) {
  auto link = Link();
  Say(*link, "ugv1", kUavToken);
  ASSERT_EQ(refused_.size(), 1u);
  EXPECT_EQ(refused_[0].code, "auth_failed");
  EXPECT_FALSE(refused_[0].seq);
  EXPECT_EQ(auth_failures_, 1u);
  EXPECT_EQ(robots_->Find("ugv1"), nullptr);
  EXPECT_TRUE(SentTo(link->session()->id()).empty());
  testing::ClientRead read;
  do {
    read = link->Read(std::chrono::seconds(5));
  } while (!read.error);
  EXPECT_EQ(read.error, websocket::error::closed);
  EXPECT_EQ(link->close_reason().code, websocket::close_code::policy_error);

  auto uav = Link();
  Say(*uav, "uav1", kUavToken, "boot-A", robot_link::RobotKind::kUgv);
  EXPECT_EQ(refused_.back().code, "auth_failed");  // Provisioned as a UAV.
  auto ghost = Link();
  Say(*ghost, "ghost", kUgvToken);
  EXPECT_EQ(refused_.back().code, "auth_failed");
  EXPECT_EQ(auth_failures_, 3u);
}

// A robot reconnecting before its old TCP connection timed out: the newer
// link wins and the old one is closed; a link already some robot's cannot
// say hello as another.
TEST_F(HelloHandlerTest, TheNewerLinkWinsAndALinkKeepsItsRobot) {
  auto first = Link(), second = Link();
  Say(*first, "ugv1", kUgvToken);
  Say(*second, "ugv1", kUgvToken);
  RobotState* robot = robots_->Find("ugv1");
  EXPECT_EQ(robot->session_id, second->session()->id());
  testing::ClientRead read;
  do {
    read = first->Read(std::chrono::seconds(5));
  } while (!read.error);
  EXPECT_EQ(first->close_reason().reason, "replaced by a newer connection");
  EXPECT_EQ(new_boots_.size(), 1u);  // The same boot: it goes on.

  Say(*second, "uav1", kUavToken, "boot-A", robot_link::RobotKind::kUav);
  ASSERT_FALSE(refused_.empty());
  EXPECT_EQ(refused_.back().code, "robot_mismatch");
  EXPECT_EQ(refused_.back().seq, 1u);
  EXPECT_EQ(robots_->Find("uav1"), nullptr);
}

// After a station restart a robot's boot goes on from the seq the database
// decided; a new boot starts from zero and its SLAM again.
TEST_F(HelloHandlerTest, ABootGoesOnFromItsStoredSeqANewOneStartsAfresh) {
  // What a station that ran before left: boot-A decided up to seq 41.
  ASSERT_TRUE(db_->SaveLastSeq("ugv1", "boot-A", 41));
  auto link = Link();
  Say(*link, "ugv1", kUgvToken, "boot-A");
  RobotState* robot = robots_->Find("ugv1");
  EXPECT_EQ(robot->seq.decided(), 41u);
  EXPECT_NE(sent_[0].second.find("\"last_seq\":41"), std::string::npos)
      << sent_[0].second;

  auto again = Link();
  Say(*again, "ugv1", kUgvToken, "boot-B");
  EXPECT_EQ(robot->seq.decided(), 0u);
  EXPECT_EQ(robot->boot_id, "boot-B");
  EXPECT_EQ(new_boots_, (std::vector<std::string>{"ugv1", "ugv1"}));
}

TEST_F(HelloHandlerTest, AtMostMaxRobotsAreTracked) {
  Make(1);
  auto a = Link(), b = Link();
  Say(*a, "ugv1", kUgvToken);
  Say(*b, "uav1", kUavToken, "boot-A", robot_link::RobotKind::kUav);
  ASSERT_EQ(refused_.size(), 1u);
  EXPECT_EQ(refused_[0].code, "too_many_robots");
  EXPECT_EQ(robots_->size(), 1u);
}

}  // namespace
}  // namespace canary::server
