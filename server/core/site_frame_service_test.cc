#include "server/core/site_frame_service.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;

const geo::SiteOrigin kConfigured{{50.9296, 13.3400, 400.0}, 0.0};
// Where GPS says the site frame really is: its origin 30 m east and 40 m
// north of the configured one, its x axis 0.5 rad from east.
constexpr double kTrueEastM = 30, kTrueNorthM = 40, kTrueYawRad = 0.5;

geo::LocalFrame FrameOf(const geo::SiteOrigin& site) {
  return geo::LocalFrame::Create(site).value();
}

// A real SQLite file, a clock the test moves, and the hooks recorded.
class SiteFrameServiceTest : public ::testing::Test {
 protected:
  std::unique_ptr<SiteFrameService> Make(geo::SiteOrigin configured) {
    return std::make_unique<SiteFrameService>(
        SiteFrameOptions{}, FrameOf(configured), &db_.store(), &clock_,
        SiteFrameService::Hooks{
            [this](const std::string&,
                   double t_s) -> std::optional<mapping::Pose2D> {
              if (slam_shift_x_m == 0) return std::nullopt;
              const auto p = TrackAt(t_s);
              return mapping::Pose2D{p.x_m + slam_shift_x_m, p.y_m, 0};
            },
            [this](const geo::LocalFrame&) { ++tie_changes; },
            [this] { ++continuations; }, [this] { ++regeoreferenced; },
            [this](const std::string&) { ++storage_errors; }});
  }

  // The robot's track: a 40 m square, a pose every 1.5 m, at 1 m/s.
  static Pose3 TrackAt(double t_s) {
    const double s = std::fmod(t_s, 160.0);
    const int side = static_cast<int>(s / 40);
    const double d = s - side * 40;
    switch (side) {
      case 0:
        return {d, 0, 0, 0};
      case 1:
        return {40, d, 0, 0};
      case 2:
        return {40 - d, 40, 0, 0};
      default:
        return {0, 40 - d, 0, 0};
    }
  }
  // The fix GPS gives where the robot is at 'pose' (σ 0.5 m).
  robot_link::GpsFix FixAt(const Pose3& pose) const {
    const double e = kTrueEastM + pose.x_m * std::cos(kTrueYawRad) -
                     pose.y_m * std::sin(kTrueYawRad);
    const double n = kTrueNorthM + pose.x_m * std::sin(kTrueYawRad) +
                     pose.y_m * std::cos(kTrueYawRad);
    const auto g = enu_.ToGeodetic(e, n, 0);
    robot_link::GpsFix fix;
    fix.status = robot_link::GpsStatus::kFix;
    fix.lat_deg = g.lat_deg;
    fix.lon_deg = g.lon_deg;
    fix.alt_m = g.alt_m;
    fix.covariance_type = 2;
    fix.position_covariance_m2[0] = fix.position_covariance_m2[4] = 0.25;
    return fix;
  }
  // Drives 'n' fixes along the track from t_s on (1.5 s apart).
  void Drive(SiteFrameService& s, double& t_s, int n) {
    for (int i = 0; i < n; ++i, t_s += 1.5) {
      s.AddFix("ugv1", TrackAt(t_s), FixAt(TrackAt(t_s)), t_s);
    }
  }
  int64_t StoreAlarm(uint64_t seq, double x_m, double y_m) {
    storage::AlarmRecord a;
    a.robot = "ugv1";
    a.boot_id = "boot";
    a.seq = seq;
    a.sensor_id = "pid";
    a.gas = "CH4";
    a.unit = "%LEL";
    a.value = 20;
    a.level = "A1";
    a.x_m = x_m;
    a.y_m = y_m;
    const auto g = FrameOf(kConfigured).ToGeodetic(x_m, y_m, 0);
    a.lat_deg = g.lat_deg;
    a.lon_deg = g.lon_deg;
    a.time = a.robot_time = a.received = clock_.Now();
    auto id = db_->InsertAlarm(a);
    EXPECT_TRUE(id.has_value()) << id.error().message;
    return id.value_or(0);
  }
  storage::AlarmRecord Alarm(int64_t id) {
    auto a = db_->FindAlarm(id);
    EXPECT_TRUE(a.has_value() && a->has_value());
    return a.has_value() && a->has_value() ? **a : storage::AlarmRecord{};
  }
  // Runs the pages the service asked for, as the pipeline would.
  void RunContinuations(SiteFrameService& s) {
    for (int guard = 0; continuations > 0 && guard < 1000; ++guard) {
      --continuations;
      s.ContinueRegeoreference();
    }
  }

  testing::TempStore db_;
  ManualClock clock_;
  std::unique_ptr<SiteFrameService> service_;
  const geo::LocalFrame enu_ = FrameOf({kConfigured.origin, 0.0});
  double slam_shift_x_m = 0;
  int tie_changes = 0, continuations = 0, regeoreferenced = 0,
      storage_errors = 0;
};

TEST_F(SiteFrameServiceTest,
       FixesAlongTheTrackTieTheSiteFrameWhereGpsSaysItIs) {
  service_ = Make(kConfigured);
  service_->Load();
  EXPECT_EQ(service_->view().source, "configured");
  double t = 0;
  Drive(*service_, t, 10);  // Too few and too close together yet.
  EXPECT_EQ(service_->view().source, "configured");
  Drive(*service_, t, 110);
  const auto view = service_->view();
  ASSERT_EQ(view.source, "gps_fit") << view.last_refusal;
  EXPECT_EQ(service_->counters().changes, 1u);  // Later refits: no change.
  EXPECT_EQ(service_->counters().fixes_paired, 120u);
  EXPECT_EQ(tie_changes, 1);
  const auto truth = enu_.ToGeodetic(kTrueEastM, kTrueNorthM, 0);
  double e, n, u;
  enu_.ToLocal(view.site.origin, &e, &n, &u);
  EXPECT_NEAR(e, kTrueEastM, 0.01);
  EXPECT_NEAR(n, kTrueNorthM, 0.01);
  EXPECT_NEAR(view.site.origin.lat_deg, truth.lat_deg, 1e-6);
  EXPECT_NEAR(view.site.x_axis_from_east_rad, kTrueYawRad, 1e-4);
  ASSERT_TRUE(view.fit.has_value());
  EXPECT_LT(view.fit->rms_residual_m, 0.01);
  EXPECT_EQ(view.applied_at, clock_.Now());
  // A point of the site frame now lands where GPS puts it.
  const auto g = service_->frame().ToGeodetic(40, 40, 0);
  const auto want = FixAt({40, 40, 0, 0});
  EXPECT_NEAR(g.lat_deg, want.lat_deg, 1e-7);
  EXPECT_NEAR(g.lon_deg, want.lon_deg, 1e-7);
}

TEST_F(SiteFrameServiceTest, NoFixesAndBadFixesAreNotPaired) {
  service_ = Make(kConfigured);
  service_->Load();
  auto fix = FixAt({0, 0, 0, 0});
  fix.status = robot_link::GpsStatus::kNoFix;
  service_->AddFix("ugv1", {0, 0, 0, 0}, fix, 0);
  fix = FixAt({0, 0, 0, 0});
  service_->AddFix("ugv1", {std::nan(""), 0, 0, 0}, fix, 1);
  EXPECT_EQ(service_->counters().fixes_paired, 0u);
}

TEST_F(SiteFrameServiceTest,
       ATieChangesAtMostOncePerIntervalAndOnlyForABetterFit) {
  service_ = Make(kConfigured);
  service_->Load();
  double t = 0;
  Drive(*service_, t, 120);
  ASSERT_EQ(service_->counters().changes, 1u);
  // SLAM revises the whole past 5 m along x: the tie must follow, but not
  // within 30 s of the last change.
  slam_shift_x_m = 5;
  Drive(*service_, t, 10);
  EXPECT_EQ(service_->counters().changes, 1u);
  EXPECT_EQ(service_->view().last_refusal.rfind("waits", 0), 0u)
      << service_->view().last_refusal;
  clock_.Advance(31s);
  Drive(*service_, t, 10);
  EXPECT_EQ(service_->counters().changes, 2u) << service_->view().last_refusal;
  double e, n, u;
  enu_.ToLocal(service_->view().site.origin, &e, &n, &u);
  EXPECT_NEAR(e, kTrueEastM - 5 * std::cos(kTrueYawRad), 0.01);
  EXPECT_NEAR(n, kTrueNorthM - 5 * std::sin(kTrueYawRad), 0.01);
}

TEST_F(SiteFrameServiceTest,
       ThisRunsStoredAlarmsMoveToTheNewTieAndEarlierRunsKeepTheirs) {
  const int64_t earlier = StoreAlarm(1, 10, 10);
  service_ = Make(kConfigured);
  service_->Load();
  std::vector<int64_t> ours;
  for (int i = 0; i < 3; ++i) ours.push_back(StoreAlarm(2 + i, 5.0 * i, 20));
  const auto before = Alarm(earlier);
  double t = 0;
  Drive(*service_, t, 120);
  ASSERT_EQ(service_->counters().changes, 1u);
  EXPECT_TRUE(service_->view().regeoreferencing);
  RunContinuations(*service_);
  EXPECT_FALSE(service_->view().regeoreferencing);
  EXPECT_EQ(regeoreferenced, 1);
  EXPECT_EQ(service_->counters().alarms_regeoreferenced, 3u);
  for (int64_t id : ours) {
    const auto a = Alarm(id);
    const auto want = service_->frame().ToGeodetic(a.x_m, a.y_m, a.z_m);
    EXPECT_NEAR(a.lat_deg, want.lat_deg, 1e-9) << id;
    EXPECT_NEAR(a.lon_deg, want.lon_deg, 1e-9) << id;
  }
  EXPECT_EQ(Alarm(earlier).lat_deg, before.lat_deg);
  EXPECT_EQ(Alarm(earlier).lon_deg, before.lon_deg);
  EXPECT_EQ(storage_errors, 0);
}

TEST_F(SiteFrameServiceTest,
       ARestartKeepsTheFittedTieAndFinishesAnUnfinishedJob) {
  service_ = Make(kConfigured);
  service_->Load();
  const int64_t id = StoreAlarm(1, 12, 3);
  double t = 0;
  Drive(*service_, t, 120);
  ASSERT_EQ(service_->counters().changes, 1u);
  const auto fitted = service_->view().site;
  // Stopped before any page ran.
  continuations = 0;
  service_ = Make(kConfigured);
  service_->Load();
  EXPECT_EQ(service_->view().source, "gps_fit");
  EXPECT_EQ(service_->view().site.origin.lat_deg, fitted.origin.lat_deg);
  EXPECT_EQ(service_->view().site.x_axis_from_east_rad,
            fitted.x_axis_from_east_rad);
  ASSERT_EQ(continuations, 1);
  RunContinuations(*service_);
  const auto a = Alarm(id);
  EXPECT_NEAR(a.lat_deg, service_->frame().ToGeodetic(12, 3, 0).lat_deg, 1e-9);
  // A site surveyed again (a new configured origin) drops the old fit.
  service_ = Make({{50.93, 13.34, 400.0}, 0.0});
  service_->Load();
  EXPECT_EQ(service_->view().source, "configured");
  EXPECT_EQ(service_->view().site.origin.lat_deg, 50.93);
}

}  // namespace
}  // namespace canary::server
