#include "server/api/planning_map_cache.h"

#include <gtest/gtest.h>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

namespace canary::server {
namespace {

namespace http = boost::beast::http;

TEST(PlanningMapCacheTest, AnswersTheNewestMapFromAnyThread) {
  PlanningMapCache cache;
  const HttpRequest request{http::verb::get, "/api/planning/map", 11};
  HttpResponse r = cache.Get(request);
  EXPECT_EQ(r.result(), http::status::not_found);
  EXPECT_NE(r.body().find("no_planning_map"), std::string::npos);

  mapping::PlanningMap map;
  map.version = 3;
  map.graph.nodes = {{0, 0}, {1, 1}};
  map.graph.node_shapes = {{-1, -1}, {-1, -1}};
  map.graph.edges = {{0, 1}};
  cache.Set(map, 0.25);
  // Readers on other threads while a newer map comes.
  std::vector<std::thread> readers;
  std::vector<int> versions(4, 0);
  for (int i = 0; i < 4; ++i) {
    readers.emplace_back([&, i] {
      const auto body =
          nlohmann::json::parse(cache.Get(request).body(), nullptr, false);
      versions[i] = body.value("version", 0);
    });
  }
  map.version = 4;
  cache.Set(map, 0.5);
  for (auto& t : readers) t.join();
  for (int v : versions) EXPECT_TRUE(v == 3 || v == 4) << v;
  r = cache.Get(request);
  ASSERT_EQ(r.result(), http::status::ok);
  const auto body = nlohmann::json::parse(r.body());
  EXPECT_EQ(body["version"], 4);
  EXPECT_EQ(body["edges"].size(), 1u);
}

}  // namespace
}  // namespace canary::server
