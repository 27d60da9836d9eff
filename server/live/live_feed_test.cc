// LiveFeed over real sessions on loopback (server/net/testing): what each
// dashboard receives, who lags, who has left.
#include "server/live/live_feed.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;
using testing::Eventually;
using testing::RecordingHandler;
using testing::WebSocketPair;

TEST(LiveFeedTest, EveryDashboardGetsEveryFrameInOrder) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketPair a(ChannelKind::kLive, handler, WebSocketLimits{});
  WebSocketPair b(ChannelKind::kLive, handler, WebSocketLimits{});
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 2; }));
  LiveFeed feed;
  EXPECT_TRUE(feed.empty());
  feed.Add(a.session());
  feed.Add(b.session());
  feed.Add(a.session());  // Twice is once.
  EXPECT_EQ(feed.size(), 2u);
  for (int i = 0; i < 10; ++i) feed.Broadcast("f" + std::to_string(i), i == 5);
  for (WebSocketPair* pair : {&a, &b}) {
    for (int i = 0; i < 10; ++i) {
      const auto read = pair->Read(5s);
      ASSERT_FALSE(read.error) << read.error.message();
      EXPECT_EQ(read.message, "f" + std::to_string(i));
    }
  }
  EXPECT_EQ(feed.dropped_frames(), 0u);
  EXPECT_TRUE(feed.TakeLagging(std::chrono::steady_clock::now(), 10s).empty());
  feed.Remove(a.session()->id());
  feed.Broadcast("only b", false);
  EXPECT_EQ(b.Read(5s).message, "only b");
  EXPECT_EQ(a.Read(300ms).error, boost::asio::error::timed_out);
  ASSERT_EQ(feed.Sessions().size(), 1u);
  EXPECT_EQ(feed.Sessions()[0]->id(), b.session()->id());
}

TEST(LiveFeedTest, ASlowDashboardIsNamedForAResyncAndTheOthersAreNot) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits small;
  small.max_queued_frames = 4;
  WebSocketPair slow(ChannelKind::kLive, handler, small);
  WebSocketPair quick(ChannelKind::kLive, handler, WebSocketLimits{});
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 2; }));
  LiveFeed feed;
  feed.Add(slow.session());
  feed.Add(quick.session());
  // The quick dashboard reads as frames come; the slow one reads nothing.
  const std::string tile(256 << 10, 't');
  int quick_read = 0;
  for (int i = 0; i < 128; ++i) {
    feed.Broadcast(tile, false);
    ASSERT_FALSE(quick.Read(5s).error);
    ++quick_read;
  }
  EXPECT_EQ(quick_read, 128);
  ASSERT_TRUE(Eventually([&] { return feed.dropped_frames() > 0; }));
  // The feed's count is the sessions' own, added on their strands.
  EXPECT_TRUE(Eventually([&] {
    return feed.dropped_frames() == slow.session()->dropped_frames();
  }));
  const auto t0 = std::chrono::steady_clock::now();
  const auto lagging = feed.TakeLagging(t0, 10s);
  ASSERT_EQ(lagging.size(), 1u);
  EXPECT_EQ(lagging[0]->id(), slow.session()->id());
  EXPECT_TRUE(feed.TakeLagging(t0, 10s).empty());  // Until it lags again.
  // It lags again at once: its next full state waits for its turn, so a
  // dashboard that cannot keep up is not sent everything every tick.
  const uint64_t dropped = feed.dropped_frames();
  for (int i = 0; i < 16; ++i) feed.Broadcast(tile, false);
  ASSERT_TRUE(Eventually([&] { return feed.dropped_frames() > dropped; }));
  EXPECT_TRUE(feed.TakeLagging(t0 + 2s, 10s).empty());
  EXPECT_TRUE(feed.TakeLagging(t0 + 9s, 10s).empty());
  const auto later = feed.TakeLagging(t0 + 10s, 10s);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_EQ(later[0]->id(), slow.session()->id());
}

TEST(LiveFeedTest, ADashboardThatLeftIsForgottenAtTheNextBroadcast) {
  auto handler = std::make_shared<RecordingHandler>();
  LiveFeed feed;
  auto staying = std::make_unique<WebSocketPair>(ChannelKind::kLive, handler,
                                                 WebSocketLimits{});
  {
    WebSocketPair leaving(ChannelKind::kLive, handler, WebSocketLimits{});
    feed.Add(leaving.session());
    feed.Add(staying->session());
    leaving.ReleaseSession();
  }  // Its connection and its io_context end here; nothing told the feed.
  EXPECT_EQ(feed.Sessions().size(), 1u);
  feed.Broadcast("still here", false);
  EXPECT_EQ(feed.size(), 1u);
  EXPECT_EQ(staying->Read(5s).message, "still here");
}

// The count is cumulative: what a lagging dashboard lost still counts after
// it has left and its session is gone (the load benchmark reads /api/health
// after its dashboards close).
TEST(LiveFeedTest, FramesDroppedForADashboardThatLeftStillCount) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits small;
  small.max_queued_frames = 4;
  LiveFeed feed;
  uint64_t lost = 0;
  {
    WebSocketPair slow(ChannelKind::kLive, handler, small);
    ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
    feed.Add(slow.session());
    const std::string tile(256 << 10, 't');
    for (int i = 0; i < 128; ++i) feed.Broadcast(tile, false);
    ASSERT_TRUE(
        Eventually([&] { return slow.session()->dropped_frames() > 0; }));
    ASSERT_TRUE(Eventually([&] {
      return feed.dropped_frames() == slow.session()->dropped_frames();
    }));
    lost = feed.dropped_frames();
    feed.Remove(slow.session()->id());
    slow.ReleaseSession();
  }  // Its connection and its io_context end here.
  EXPECT_TRUE(feed.Sessions().empty());
  EXPECT_GE(feed.dropped_frames(), lost);
  EXPECT_GT(feed.dropped_frames(), 0u);
  // A dashboard that joins later adds to it, from zero of its own.
  WebSocketPair next(ChannelKind::kLive, handler, WebSocketLimits{});
  feed.Add(next.session());
  feed.Broadcast("hello again", false);
  EXPECT_EQ(next.Read(5s).message, "hello again");
  EXPECT_GE(feed.dropped_frames(), lost);
}

}  // namespace
}  // namespace canary::server
