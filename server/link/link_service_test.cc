// LinkService as the station assembles it, over a real session on loopback
// and the real core services on a real database: odometry, scans, gas
// readings, GPS fixes, warnings and depth clouds reach their services, SLAM's
// updates come back, and what one service refuses goes back on the robot's
// link.
#include "server/link/link_service.h"

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "common/security/token.h"
#include "mapping/gas/gas_alarm_rules.h"
#include "server/core/testing/quiet_services.h"
#include "server/core/testing/recording_display.h"
#include "server/core/testing/temp_store.h"
#include "server/link/testing/robot_messages.h"
#include "server/link/testing/sent_frames.h"
#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using testing::RecordingHandler;
using testing::WebSocketPair;

const std::string kLinkToken = "0123456789abcdef0123456789abcdef";

class LinkServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(db_->ProvisionRobot(
        "ugv1", "ugv", security::Sha256Hex(kLinkToken), clock_.Now(), false));
    auto store = storage::StationStore::Open(db_.path());
    ASSERT_TRUE(store.has_value()) << store.error().message;
    CoreOptions options;
    options.thresholds = mapping::DefaultGasThresholds();
    CoreServices::Hooks hooks;
    hooks.slam_pose_at = [](const std::string&, double) {
      return std::optional<mapping::Pose2D>{};
    };
    hooks.later = [](std::function<void()>) {};
    hooks.send_command = [](const storage::CommandRecord&) { return false; };
    core_ = std::make_unique<CoreServices>(
        options, std::move(*store), testing::TestSiteFrame(), &clock_,
        &display_, &site3d_, &vision_, std::move(hooks));
    link_ = std::make_unique<LinkService>(
        LinkServiceOptions{{}, {}, {}, "9.9.9"},
        LinkService::Deps{core_.get(), &links_, &clock_, &site3d_, &vision_,
                          nullptr,
                          [this](uint64_t id, const std::string& frame) {
                            sent_.push_back({id, frame});
                          },
                          [this] { return shed_; }});
    pair_ = std::make_unique<WebSocketPair>(
        ChannelKind::kRobot, std::make_shared<RecordingHandler>(),
        WebSocketLimits{}, "/robot");
    links_.Opened(pair_->session(), clock_.SteadyNow());
  }
  void TearDown() override {
    site3d_.Stop();
    vision_.Stop();
  }
  // 'payload' as seq 'seq' stamped t_s after now, through the wire format.
  template <class Payload>
  void Send(uint64_t seq, Payload payload, double t_s = 0) {
    robot_link::FrameFacts facts;
    auto decoded = testing::AsReceived("ugv1", seq, std::move(payload),
                                       clock_.Now(), t_s, &facts);
    ASSERT_TRUE(decoded) << decoded.error().message;
    link_->handler.Handle(pair_->session(), std::move(decoded), facts,
                          clock_.Now());
  }
  void Hello() {
    robot_link::Hello h;
    h.kind = robot_link::RobotKind::kUgv;
    h.token = kLinkToken;
    h.boot_id = "boot-A";
    h.sensors = {{"mox", "gas", "CH4", "%vol", "mox"},
                 {"ec", "gas", "CO", "ppm", "electrochemical"}};
    Send(0, h);
  }
  static robot_link::Odometry Odometry(double x_m) {
    robot_link::Odometry o;
    o.x_m = x_m;
    return o;
  }
  static robot_link::LaserScanMessage Scan(double range_m) {
    return testing::WallScan(range_m);
  }
  std::vector<std::string> ErrorsSent() const {
    return testing::FieldOfEach(sent_, pair_->session()->id(), "code");
  }

  testing::TempStore db_;
  ManualClock clock_;
  LinkRegistry links_;
  testing::RecordingDisplay display_;
  Site3d site3d_;
  VisionWorker vision_;
  std::unique_ptr<CoreServices> core_;
  std::unique_ptr<LinkService> link_;
  std::unique_ptr<WebSocketPair> pair_;
  testing::SentFrames sent_;
  bool shed_ = false;
};

TEST_F(LinkServiceTest, EachMessageReachesItsService) {
  Hello();
  RobotState* robot = link_->robots.Find("ugv1");
  ASSERT_NE(robot, nullptr);
  EXPECT_TRUE(robot->connected());
  Send(1, Odometry(0), 0);
  Send(2, Odometry(1), 1);
  // The motion service: the robot's pose, and its 3D track.
  ASSERT_TRUE(robot->view.pose);
  EXPECT_DOUBLE_EQ(robot->view.pose->x_m, 1);
  EXPECT_EQ(site3d_.Scene().tracks.count("ugv1"), 1u);
  // The site map, at the pose interpolated to the scan's stamp (x = 0.5).
  Send(3, Scan(2.0), 0.5);
  EXPECT_EQ(link_->mapping.counters().scans_inserted, 1u);
  const auto wall = link_->mapping.grid().ProbabilityAt(2.5, 0);
  ASSERT_TRUE(wall);
  EXPECT_GT(*wall, 0.5);
  // The gas pipeline: a reading over the A2 limit, raised where it was
  // taken.
  Send(4, robot_link::GasReading{"mox", "CH4", 1.8, "%vol", "mox"}, 0.5);
  auto alarms = db_->ListAlarms(10, 0);
  ASSERT_TRUE(alarms.has_value());
  ASSERT_EQ(alarms->size(), 1u);
  EXPECT_EQ((*alarms)[0].level, "A2");
  EXPECT_NEAR((*alarms)[0].x_m, 0.5, 1e-6);
  EXPECT_EQ(core_->gas_maps.List().size(), 1u);
  ASSERT_EQ(display_.gas.size(), 1u);  // Shown.
  ASSERT_EQ(display_.alarms.size(), 1u);
  EXPECT_EQ(display_.alarms[0].how, "raised");
  // In 3D too: the robot's reading where it was.
  ASSERT_EQ(site3d_.Scene().gas_readings.size(), 1u);
  EXPECT_TRUE(ErrorsSent().empty());
  // A GPS fix: shown on the robot.
  robot_link::GpsFix fix;
  fix.status = robot_link::GpsStatus::kFix;
  fix.lat_deg = 50.9297;
  fix.lon_deg = 13.3401;
  Send(5, fix, 0.5);
  ASSERT_TRUE(robot->view.gps);
  EXPECT_DOUBLE_EQ(robot->view.gps->lat_deg, 50.9297);
  // The robot's own warning: stored once, as a warning.
  robot_link::Warning warning;
  warning.sensor_id = "ec";
  warning.gas = "CO";
  warning.value = 60;
  warning.unit = "ppm";
  warning.level = "A2";
  warning.threshold = 50;
  warning.x_m = 0.5;
  Send(6, warning, 0.5);
  alarms = db_->ListAlarms(10, 0);
  ASSERT_TRUE(alarms.has_value());
  ASSERT_EQ(alarms->size(), 2u);
  EXPECT_EQ(core_->alarms.counters().warnings_stored, 1u);
  // A depth cloud in the robot's frame: to the 3D worker, at the pose.
  robot_link::PointCloud cloud;
  cloud.sensor_id = "kinect";
  cloud.values = {1, 0, 0.5, 1.2, 0.1, 0.5};
  Send(7, cloud, 0.5);
  EXPECT_TRUE(testing::Eventually(
      [&] { return site3d_.counters().clouds_inserted == 1; }));
  EXPECT_EQ(link_->mapping.counters().clouds_without_pose, 0u);
  // Shed under overload: counted, not mapped.
  shed_ = true;
  Send(8, Scan(3.0), 1);
  EXPECT_EQ(link_->mapping.counters().scans_shed, 1u);
  EXPECT_EQ(link_->mapping.counters().scans_inserted, 1u);
}

TEST_F(LinkServiceTest, AReadingThePipelineRefusesIsAnErrorOnTheLink) {
  Hello();
  Send(1, Odometry(0), 0);
  // Only a raw signal, from a cell the station has no calibration of.
  robot_link::GasReading raw{"ec", "CO", 0, "ppm", "electrochemical"};
  raw.has_value = false;
  robot_link::RawGasSignal signal;
  signal.value = 1.5;
  signal.unit = "uA";
  raw.raw = signal;
  Send(2, raw, 0);
  const auto errors = ErrorsSent();
  ASSERT_EQ(errors.size(), 1u) << (errors.empty() ? "" : errors[0]);
  EXPECT_EQ(errors[0], "uncalibrated_signal");
  EXPECT_TRUE(core_->gas_maps.List().empty());
  EXPECT_EQ(link_->handler.counters().messages_rejected, 1u);
}

// With SLAM on, a ground robot's scans go to its filter, and its updates
// come back through the pipeline's next turn.
TEST_F(LinkServiceTest, WithSlamScansGoToTheFilterAndUpdatesComeBackLater) {
  std::vector<std::function<void()>> later;
  std::mutex mutex;
  link_->StartSlam(SlamWorkerOptions{}, [&](std::function<void()> work) {
    std::lock_guard<std::mutex> lock(mutex);  // From the SLAM thread.
    later.push_back(std::move(work));
  });
  Hello();
  Send(1, Odometry(0), 0);
  Send(2, Scan(2.0), 0);
  Send(3, Odometry(0.5), 0.5);
  Send(4, Scan(2.0), 0.5);
  EXPECT_EQ(link_->slam->counters().scans_submitted, 2u);
  // Not drawn at the odometry pose: the map comes from the filter.
  EXPECT_EQ(link_->mapping.grid().tile_count(), 0u);
  const bool answered = testing::Eventually([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !later.empty();
  });
  link_->StopSlam();  // Before 'later' and 'mutex' go, whatever happened.
  ASSERT_TRUE(answered);
  for (auto& work : later) work();  // The pipeline's turn.
  EXPECT_FALSE(link_->robots.Find("ugv1")->slam_trajectory.empty());
}

}  // namespace
}  // namespace canary::server
