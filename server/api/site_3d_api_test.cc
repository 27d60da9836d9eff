// The 3D routes over the real 3D and vision workers, called as the router
// calls them (no sockets); relocalisations answered on a pipeline
// io_context the test runs.
#include "server/api/site_3d_api.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <chrono>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "server/api/routes.h"
#include "server/core/testing/temp_store.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;
using Json = nlohmann::json;

class Site3dApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto auth = AuthService::Open(db_.path(), {}, clock_.Now());
    ASSERT_TRUE(auth) << auth.error().message;
    auth_ = *auth;
    api_.emplace(Site3dApi::Deps{
        &site3d_, &vision_, auth_.get(), &clock_, &pipeline_,
        [](const std::string& robot) { return robot == "ugv1"; },
        [this](const std::string& robot, const mapping::Pose2D& seen, double) {
          applied_.push_back({robot, seen.x_m});
          return std::string("applied");
        }});
  }
  static ApiCall Call(http::verb method, const std::string& path) {
    RouteMatch m = MatchRoute(method, path);
    EXPECT_NE(m.route, nullptr) << path;
    ApiCall call;
    call.route = m.route;
    call.params = m.params;
    call.identity = Identity{"olga", Role::kOperator, "", "", {}};
    call.remote = "127.0.0.1";
    return call;
  }
  HttpResponse Get(const std::string& path) {
    return api_->Get(HttpRequest{http::verb::get, path, 11},
                     Call(http::verb::get, path.substr(0, path.find('?'))));
  }
  // POST /api/robots/ROBOT/relocalize with 'body'; the answer, after the
  // vision worker and the pipeline have had their turns.
  std::optional<HttpResponse> Relocalize(const std::string& robot,
                                         const std::string& body) {
    const std::string path = "/api/robots/" + robot + "/relocalize";
    HttpRequest req{http::verb::post, path, 11};
    req.body() = body;
    std::optional<HttpResponse> answer;
    api_->Relocalize(req, Call(http::verb::post, path),
                     [&](HttpResponse r) { answer = std::move(r); });
    const auto until =
        std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!answer && std::chrono::steady_clock::now() < until) {
      pipeline_.restart();
      pipeline_.run_for(std::chrono::milliseconds(20));
    }
    return answer;
  }
  static Json Body(const HttpResponse& res) {
    return Json::parse(res.body(), nullptr, false);
  }

  testing::TempStore db_;
  ManualClock clock_;
  std::shared_ptr<AuthService> auth_;
  Site3d site3d_;
  VisionWorker vision_;
  boost::asio::io_context pipeline_;
  std::optional<Site3dApi> api_;
  std::vector<std::pair<std::string, double>> applied_;
};

TEST_F(Site3dApiTest, AnEmptySiteAnswersEveryRouteHonestly) {
  HttpResponse r = Get("/api/map3d/voxels");
  ASSERT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(Body(r)["count"], 0);
  EXPECT_EQ(Body(r)["frame"], "site");
  r = Get("/api/map3d/octomap.bt");
  EXPECT_EQ(r.result(), http::status::not_found);
  EXPECT_EQ(Body(r)["error"], "empty_map");
  r = Get("/api/scene3d");
  ASSERT_EQ(r.result(), http::status::ok);
  EXPECT_TRUE(Body(r).contains("landmarks"));
  r = Get("/api/featuremap.ply");
  EXPECT_EQ(r.result(), http::status::not_found);
  EXPECT_EQ(Body(r)["error"], "empty_feature_map");
  r = Get("/api/gasmaps3d/CH4");
  EXPECT_EQ(r.result(), http::status::not_found);
  EXPECT_EQ(Body(r)["error"], "unknown_gas");
}

TEST_F(Site3dApiTest, VoxelsShowTheCloudsAndTheirCountIsCapped) {
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 50; ++i) points.emplace_back(0.2f * i, 1.0f, 0.5f);
  ASSERT_TRUE(site3d_.SubmitCloud("ugv1", {0, 0, 0.3}, points));
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (site3d_.Voxels(10).version == 0 &&
         std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  HttpResponse r = Get("/api/map3d/voxels?max=3");
  ASSERT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(Body(r)["count"], 3);
  EXPECT_EQ(Body(r)["truncated"], true);
  r = Get("/api/map3d/octomap.bt");
  ASSERT_EQ(r.result(), http::status::ok);
  EXPECT_EQ(r[http::field::content_type], "application/octet-stream");
}

TEST_F(Site3dApiTest, ARelocalisationIsCheckedThenAnsweredByTheVisionWorker) {
  auto r = Relocalize("ghost", "{}");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->result(), http::status::not_found);
  r = Relocalize("ugv1", R"({"apply":"yes"})");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->result(), http::status::bad_request);
  // Nothing to match against yet: the worker says so, the pipeline answers.
  r = Relocalize("ugv1", R"({"apply":true})");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->result(), http::status::conflict);
  const std::string code = Body(*r)["error"];
  EXPECT_TRUE(code == "no_stereo_frame" || code == "empty_feature_map") << code;
  EXPECT_TRUE(applied_.empty());
  EXPECT_EQ(api_->relocalizations(), 0u);
}

}  // namespace
}  // namespace canary::server
