#include "mapping/evaluation/relation_metric.h"

#include <gtest/gtest.h>

#include <cmath>

namespace canary::mapping {
namespace {

// A robot driving a quarter circle of radius 5 m, one pose a second.
std::vector<StampedPose> Arc() {
  std::vector<StampedPose> out;
  for (int i = 0; i <= 10; ++i) {
    const double a = i * M_PI / 20;
    out.push_back({100.0 + i, {5 * std::sin(a), 5 - 5 * std::cos(a), a}});
  }
  return out;
}

std::vector<Relation> TrueRelations(const std::vector<StampedPose>& t, int k) {
  std::vector<Relation> out;
  for (std::size_t i = 0; i + k < t.size(); ++i) {
    out.push_back(
        {t[i].t_s, t[i + k].t_s, Compose(Inverse(t[i].pose), t[i + k].pose)});
  }
  return out;
}

TEST(RelationMetricTest, TheTruthScoresZeroAndARigidMoveToo) {
  const auto truth = Arc();
  const auto relations = TrueRelations(truth, 3);
  auto score = ScoreRelations(truth, relations);
  EXPECT_EQ(score.relations, relations.size());
  EXPECT_EQ(score.unmatched, 0u);
  EXPECT_NEAR(score.translation_m.mean, 0, 1e-12);
  EXPECT_NEAR(score.rotation_deg.max, 0, 1e-9);
  // The same trajectory moved and turned as a whole: relations do not care.
  std::vector<StampedPose> moved = truth;
  for (auto& p : moved) p.pose = Compose({12, -3, 0.8}, p.pose);
  score = ScoreRelations(moved, relations);
  EXPECT_NEAR(score.translation_m.max, 0, 1e-9);
  EXPECT_NEAR(score.rotation_deg.max, 0, 1e-9);
}

TEST(RelationMetricTest, AHeadingErrorShowsInEveryLaterRelationOnce) {
  const auto truth = Arc();
  const auto relations = TrueRelations(truth, 1);
  // From pose 5 on the estimate is turned by 2 degrees about pose 5 (a
  // scan-matching error at one step).
  std::vector<StampedPose> est = truth;
  const double kick = 2 * M_PI / 180;
  for (std::size_t i = 5; i < est.size(); ++i) {
    const Pose2D in_5 = Compose(Inverse(truth[5].pose), truth[i].pose);
    est[i].pose = Compose(Compose(truth[5].pose, {0, 0, kick}), in_5);
  }
  // Only the relation 4 -> 5 sees the rotation; the later ones are unchanged
  // (relations measure local consistency, not the accumulated drift).
  const auto score = ScoreRelations(est, relations);
  EXPECT_EQ(score.relations, 10u);
  EXPECT_NEAR(score.rotation_deg.max, 2.0, 1e-9);
  EXPECT_NEAR(score.rotation_deg.mean, 0.2, 1e-9);
  EXPECT_NEAR(score.rotation_sq_deg2.mean, 0.4, 1e-9);
  EXPECT_NEAR(score.translation_m.max, 0, 1e-9);
}

TEST(RelationMetricTest, TimestampsMatchWithinTheTolerance) {
  const auto truth = Arc();
  auto relations = TrueRelations(truth, 2);
  relations.push_back({55.0, 101.0, {}});      // Before the log.
  relations.push_back({101.0004, 103.0, {}});  // Within 1 ms: scored.
  const auto score = ScoreRelations(truth, relations);
  EXPECT_EQ(score.unmatched, 1u);
  EXPECT_EQ(score.relations, relations.size() - 1);
  EXPECT_EQ(ScoreRelations({}, relations).unmatched, relations.size());
}

TEST(RelationMetricTest, ParsesTheKuemmerleFormat) {
  auto r = ParseRelations(
      "# t1 t2 x y z roll pitch yaw\n"
      "1134864642.914187 1134864643.553180 0.243577 0.022526 0 0 0 0.781721\n"
      "\n"
      "3 4 -1 2 0 0 0 -0.5\r\n");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  EXPECT_DOUBLE_EQ((*r)[0].t1_s, 1134864642.914187);
  EXPECT_DOUBLE_EQ((*r)[0].second_in_first.x_m, 0.243577);
  EXPECT_DOUBLE_EQ((*r)[0].second_in_first.yaw_rad, 0.781721);
  EXPECT_DOUBLE_EQ((*r)[1].second_in_first.y_m, 2);
  for (const char* bad : {"1 2 3\n", "1 2 3 4 5 6 7 x\n", "1 2 3 4 5 6 7 nan\n",
                          "1 2 3 4 5 6 7 8 9\n"}) {
    SCOPED_TRACE(bad);
    auto e = ParseRelations(std::string("0 1 0 0 0 0 0 0\n") + bad);
    ASSERT_FALSE(e.has_value());
    EXPECT_EQ(e.error().code, "bad_relation");
    EXPECT_NE(e.error().message.find("line 2"), std::string::npos);
  }
}

}  // namespace
}  // namespace canary::mapping
