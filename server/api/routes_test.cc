#include "server/api/routes.h"

#include <gtest/gtest.h>

#include <set>

namespace canary::server {
namespace {

using boost::beast::http::verb;

TEST(RoutesTest, MatchesPathsWithParameters) {
  auto m = MatchRoute(verb::post, "/api/robots/ugv1/commands");
  ASSERT_TRUE(m.route);
  EXPECT_EQ(m.route->id, RouteId::kPostCommand);
  ASSERT_EQ(m.params.size(), 1u);
  EXPECT_EQ(m.params[0], "ugv1");
  m = MatchRoute(verb::get, "/api/robots");
  ASSERT_TRUE(m.route);
  EXPECT_EQ(m.route->id, RouteId::kRobots);
  m = MatchRoute(verb::post, "/api/robots");
  ASSERT_TRUE(m.route);
  EXPECT_EQ(m.route->id, RouteId::kProvisionRobot);
  // The fixed path wins over the pattern it also fits.
  m = MatchRoute(verb::get, "/api/alarms/export");
  ASSERT_TRUE(m.route);
  EXPECT_EQ(m.route->id, RouteId::kAlarmsExport);
  m = MatchRoute(verb::get, "/api/alarms/12");
  ASSERT_TRUE(m.route);
  EXPECT_EQ(m.route->id, RouteId::kAlarm);
  EXPECT_EQ(m.params[0], "12");
}

TEST(RoutesTest, UnknownPathsAndWrongMethodsAreTold) {
  auto m = MatchRoute(verb::get, "/api/robots//commands");
  EXPECT_FALSE(m.route);
  EXPECT_FALSE(m.path_known);
  m = MatchRoute(verb::get, "/api/nothing");
  EXPECT_FALSE(m.route);
  EXPECT_FALSE(m.path_known);
  m = MatchRoute(verb::delete_, "/api/alarms");
  EXPECT_FALSE(m.route);
  EXPECT_TRUE(m.path_known);
  m = MatchRoute(verb::get, "/api/robots/ugv1/commands/extra");
  EXPECT_FALSE(m.route);
}

TEST(RoutesTest, EveryRouteIsUniqueAndOnlyLoginIsPublic) {
  std::set<std::pair<int, std::string_view>> seen;
  for (const auto& r : ApiRoutes()) {
    EXPECT_TRUE(seen.insert({static_cast<int>(r.method), r.pattern}).second)
        << r.pattern;
    EXPECT_TRUE(r.pattern.starts_with("/api/")) << r.pattern;
    if (r.access == Access::kPublic) {
      EXPECT_EQ(r.id, RouteId::kLogin);
    }
    // Anything that changes state needs more than being logged in, except
    // managing one's own session.
    if (IsStateChanging(r.method) && r.id != RouteId::kLogin &&
        r.id != RouteId::kLogout && r.id != RouteId::kChangeOwnPassword) {
      EXPECT_NE(r.access, Access::kViewer) << r.pattern;
    }
  }
}

TEST(RolesTest, RolesIncludeTheOnesBelow) {
  EXPECT_TRUE(Allows(Role::kViewer, Access::kViewer));
  EXPECT_FALSE(Allows(Role::kViewer, Access::kOperator));
  EXPECT_TRUE(Allows(Role::kOperator, Access::kOperator));
  EXPECT_FALSE(Allows(Role::kOperator, Access::kAdmin));
  EXPECT_TRUE(Allows(Role::kAdmin, Access::kOperator));
  EXPECT_EQ(ParseRole("operator"), Role::kOperator);
  EXPECT_FALSE(ParseRole("root"));
}

}  // namespace
}  // namespace canary::server
