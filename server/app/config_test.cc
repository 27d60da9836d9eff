#include "server/app/config.h"

#include <gtest/gtest.h>

namespace canary::server {
namespace {

Result<ParsedCommandLine> Parse(std::vector<const char*> args) {
  args.insert(args.begin(), "canary-station");
  return ParseCommandLine(static_cast<int>(args.size()), args.data());
}

TEST(ConfigTest, DefaultsAreLoopbackAndVarDb) {
  auto p = Parse({});
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->config.listen_host, "127.0.0.1");
  EXPECT_EQ(p->config.listen_port, 8080);
  EXPECT_EQ(p->config.db_path, "var/canary.db");
  EXPECT_EQ(p->action, CliAction::kRun);
}

TEST(ConfigTest, FlagsOverride) {
  auto p = Parse({"--listen", "127.0.0.1:0", "--db", "/tmp/x.db", "--web",
                  "/srv/web", "--threads", "2"});
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(p->config.listen_port, 0);
  EXPECT_EQ(p->config.db_path, "/tmp/x.db");
  EXPECT_EQ(p->config.web_dir, "/srv/web");
  EXPECT_EQ(p->config.network_threads, 2);
}

TEST(ConfigTest, RejectsBadFlags) {
  EXPECT_FALSE(Parse({"--listen", "8080"}).has_value());
  EXPECT_FALSE(Parse({"--listen", "127.0.0.1:99999"}).has_value());
  EXPECT_FALSE(Parse({"--bogus"}).has_value());
  EXPECT_FALSE(Parse({"--db"}).has_value());
  EXPECT_FALSE(Parse({"--config", "/no/such/file.json"}).has_value());
}

TEST(ConfigTest, ConnectionLimitsAreBounded) {
  auto p = Parse(
      {"--http-read-timeout", "3", "--max-connections-per-address", "16"});
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(p->config.http_read_timeout_s, 3);
  EXPECT_EQ(p->config.max_connections_per_address, 16);
  EXPECT_EQ(Parse({})->config.http_read_timeout_s, 30);
  EXPECT_EQ(Parse({})->config.max_connections_per_address, 128);
  for (const char* bad : {"0", "-1", "", "3.5", "99999999", "x"}) {
    SCOPED_TRACE(bad);
    EXPECT_FALSE(Parse({"--http-read-timeout", bad}).has_value());
    EXPECT_FALSE(Parse({"--max-connections-per-address", bad}).has_value());
  }
  EXPECT_FALSE(Parse({"--http-read-timeout", "3601"}).has_value());
}

TEST(ConfigTest, WebSocketLimitsPerAddressAndKindAreFlags) {
  auto p =
      Parse({"--max-robot-links-per-address", "120",
             "--max-dashboards-per-address", "8", "--max-waiting-robot-links",
             "200", "--max-waiting-robot-links-per-address", "50"});
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(p->config.links.max_robot_links_per_address, 120u);
  EXPECT_EQ(p->config.links.max_dashboards_per_address, 8u);
  EXPECT_EQ(p->config.links.max_waiting_robot_links, 200u);
  EXPECT_EQ(p->config.links.max_waiting_robot_links_per_address, 50u);
  auto hello =
      Parse({"--hello-timeout", "30", "--hello-timeout-under-pressure", "5"});
  ASSERT_TRUE(hello.has_value()) << hello.error().message;
  EXPECT_EQ(hello->config.links.hello_timeout, std::chrono::seconds(30));
  EXPECT_EQ(hello->config.links.hello_timeout_under_pressure,
            std::chrono::seconds(5));
  EXPECT_FALSE(Parse({"--hello-timeout", "0"}).has_value());
  EXPECT_FALSE(Parse({"--hello-timeout-under-pressure", "601"}).has_value());
  const LinkLimits defaults = Parse({})->config.links;
  EXPECT_EQ(defaults.max_robot_links_per_address, 96u);
  EXPECT_EQ(defaults.max_dashboards_per_address, 64u);
  for (const char* bad : {"0", "-1", "", "3.5", "10001", "x"}) {
    SCOPED_TRACE(bad);
    EXPECT_FALSE(Parse({"--max-robot-links-per-address", bad}).has_value());
    EXPECT_FALSE(Parse({"--max-waiting-robot-links", bad}).has_value());
  }
}

TEST(ConfigTest, HelpAndVersion) {
  EXPECT_EQ(Parse({"--help"})->action, CliAction::kHelp);
  EXPECT_EQ(Parse({"--version"})->action, CliAction::kVersion);
}

TEST(ConfigTest, JsonSetsSiteAndThresholds) {
  StationConfig c;
  auto s = ApplyConfigJson(
      R"({"site":{"lat_deg":-23.5,"lon_deg":-46.6,"alt_m":760,"x_axis_from_east_deg":90,"fit_from_gps":false},
      "thresholds":{"H2S":{"a1":5,"a2":10,"stel":12},"NH3":{"unit":"ppm","a1":25,"a2":35,"idlh":300,"twa":25},
                    "CO":{"twa":null}},
      "grid":{"resolution_m":0.1}})",
      &c);
  ASSERT_TRUE(s.has_value()) << s.error().message;
  EXPECT_DOUBLE_EQ(c.site.origin.lat_deg, -23.5);
  EXPECT_NEAR(c.site.x_axis_from_east_rad, M_PI / 2, 1e-12);
  EXPECT_FALSE(c.site_fit.enabled);
  EXPECT_TRUE(StationConfig{}.site_fit.enabled);
  EXPECT_FALSE(ApplyConfigJson(
      R"({"site":{"lat_deg":1,"lon_deg":2,"fit_from_gps":"yes"}})", &c));
  EXPECT_DOUBLE_EQ(c.grid.resolution_m, 0.1);
  bool saw_h2s = false, saw_nh3 = false;
  for (const auto& t : c.thresholds) {
    if (t.gas == "H2S") {
      saw_h2s = true;
      EXPECT_DOUBLE_EQ(t.a1, 5);
      EXPECT_DOUBLE_EQ(*t.idlh, 100);           // Kept from the default.
      EXPECT_DOUBLE_EQ(t.twa.value_or(0), 10);  // Kept.
      EXPECT_DOUBLE_EQ(t.stel.value_or(0), 12);
    }
    if (t.gas == "CO") {
      EXPECT_FALSE(t.twa.has_value());  // Removed by null.
      EXPECT_DOUBLE_EQ(t.stel.value_or(0), 200);
    }
    if (t.gas == "NH3") {
      saw_nh3 = true;
      EXPECT_DOUBLE_EQ(*t.idlh, 300);
      EXPECT_DOUBLE_EQ(t.twa.value_or(0), 25);
      EXPECT_FALSE(t.stel.has_value());
    }
  }
  EXPECT_TRUE(saw_h2s);
  EXPECT_TRUE(saw_nh3);
}

TEST(ConfigTest, JsonErrorsAreSpecific) {
  StationConfig c;
  auto typo = ApplyConfigJson(R"({"sight":{}})", &c);
  ASSERT_FALSE(typo.has_value());
  EXPECT_NE(typo.error().message.find("sight"), std::string::npos);
  EXPECT_FALSE(ApplyConfigJson(R"({"site":{"lat_deg":95,"lon_deg":0}})", &c)
                   .has_value());
  EXPECT_FALSE(
      ApplyConfigJson(R"({"thresholds":{"H2S":{"a1":30,"a2":20}}})", &c)
          .has_value());
  EXPECT_FALSE(
      ApplyConfigJson(R"({"thresholds":{"XX":{"unit":"ppm","a1":1}}})", &c)
          .has_value());
  EXPECT_FALSE(ApplyConfigJson(R"({"thresholds":{"H2S":{"unit":"bogus"}}})", &c)
                   .has_value());
  EXPECT_FALSE(
      ApplyConfigJson(R"({"thresholds":{"H2S":{"twa":-1}}})", &c).has_value());
  EXPECT_FALSE(ApplyConfigJson(R"({"thresholds":{"H2S":{"stel":"x"}}})", &c)
                   .has_value());
  EXPECT_FALSE(ApplyConfigJson("not json", &c).has_value());
}

TEST(ConfigTest, GasMapOptionsAreCheckedAndApplied) {
  StationConfig c;
  EXPECT_DOUBLE_EQ(c.gas_maps.kernel.kernel_width_m, 1.0);
  ASSERT_TRUE(ApplyConfigJson(
                  R"({"gas_map":{"kernel_width_m":2,"cell_size_m":0.5}})", &c)
                  .has_value());
  EXPECT_DOUBLE_EQ(c.gas_maps.kernel.kernel_width_m, 2.0);
  EXPECT_DOUBLE_EQ(c.gas_maps.kernel.cell_size_m, 0.5);
  EXPECT_FALSE(
      ApplyConfigJson(R"({"gas_map":{"kernel_width_m":0}})", &c).has_value());
  EXPECT_FALSE(ApplyConfigJson(R"({"gas_map":{"sigma":1}})", &c).has_value());
  // A kernel that would touch millions of cells per reading.
  auto huge = ApplyConfigJson(
      R"({"gas_map":{"kernel_width_m":40,"cell_size_m":0.01}})", &c);
  ASSERT_FALSE(huge.has_value());
  EXPECT_NE(huge.error().message.find("gas_map"), std::string::npos);
  EXPECT_DOUBLE_EQ(c.gas_maps.kernel.kernel_width_m, 2.0);  // Unchanged.
}

TEST(ConfigTest, SlamIsOnByDefaultAndConfigurable) {
  StationConfig c;
  EXPECT_TRUE(c.slam_enabled);
  EXPECT_EQ(c.slam.slam.particles, 30);
  ASSERT_TRUE(
      ApplyConfigJson(
          R"({"slam":{"particles":50,"seed":7,"linear_update_m":1}})", &c)
          .has_value());
  EXPECT_EQ(c.slam.slam.particles, 50);
  EXPECT_EQ(c.slam.slam.seed, 7u);
  EXPECT_DOUBLE_EQ(c.slam.slam.linear_update_m, 1.0);
  ASSERT_TRUE(ApplyConfigJson(R"({"slam":{"enabled":false}})", &c).has_value());
  EXPECT_FALSE(c.slam_enabled);
  auto zero = ApplyConfigJson(R"({"slam":{"particles":0}})", &c);
  ASSERT_FALSE(zero.has_value());
  EXPECT_NE(zero.error().message.find("slam.particles must be 1..500"),
            std::string::npos);
  EXPECT_FALSE(ApplyConfigJson(R"({"slam":{"enabled":1}})", &c).has_value());
  EXPECT_FALSE(ApplyConfigJson(R"({"slam":{"partcles":5}})", &c).has_value());
}

TEST(ConfigTest, MissionPlannerAndExploreAreaAreConfigurable) {
  StationConfig c;
  EXPECT_EQ(c.missions.planner, "ellipse");
  EXPECT_FALSE(c.missions.explore_bounds);
  ASSERT_TRUE(ApplyConfigJson(R"({"missions":{"planner":"grid","margin_m":0.1,)"
                              R"("explore_bounds":"0,0,45,31"}})",
                              &c)
                  .has_value());
  EXPECT_EQ(c.missions.planner, "grid");
  EXPECT_DOUBLE_EQ(c.missions.map.planner.grid.margin_m, 0.1);
  ASSERT_TRUE(c.missions.explore_bounds);
  EXPECT_DOUBLE_EQ(c.missions.explore_bounds->max_x_m, 45);
  EXPECT_DOUBLE_EQ(c.missions.explore_bounds->max_y_m, 31);
  auto unknown = ApplyConfigJson(R"({"missions":{"planner":"rrt"}})", &c);
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().message.find("ellipse, grid"), std::string::npos);
  EXPECT_FALSE(
      ApplyConfigJson(R"({"missions":{"margin_m":-1}})", &c).has_value());
  EXPECT_FALSE(
      ApplyConfigJson(R"({"missions":{"explore_bounds":"5,0,1,3"}})", &c)
          .has_value());
  EXPECT_FALSE(
      ApplyConfigJson(R"({"missions":{"marginm":1}})", &c).has_value());

  auto flags = Parse({"--planner", "grid", "--explore-bounds", "-1,-2,3,4"});
  ASSERT_TRUE(flags.has_value());
  EXPECT_EQ(flags->config.missions.planner, "grid");
  ASSERT_TRUE(flags->config.missions.explore_bounds);
  EXPECT_DOUBLE_EQ(flags->config.missions.explore_bounds->min_y_m, -2);
  EXPECT_FALSE(Parse({"--planner", "astar"}).has_value());
  EXPECT_FALSE(Parse({"--explore-bounds", "1,2,3"}).has_value());
  EXPECT_FALSE(Parse({"--explore-bounds", "1,2,3,4,5"}).has_value());
  EXPECT_FALSE(Parse({"--explore-bounds", "0,0,nan,4"}).has_value());
}

}  // namespace
}  // namespace canary::server
