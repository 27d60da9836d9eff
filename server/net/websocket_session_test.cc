// WebSocketSession in-process, over loopback (server/net/testing): the
// bounded queue, the read backpressure, the size limit and the close, each
// as a client sees it.
#include "server/net/websocket_session.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "server/net/testing/websocket_pair.h"

namespace canary::server {
namespace {

using namespace std::chrono_literals;
using testing::Eventually;
using testing::RecordingHandler;
using testing::WebSocketPair;
namespace websocket = boost::beast::websocket;

std::shared_ptr<const std::string> Frame(std::string text) {
  return std::make_shared<const std::string>(std::move(text));
}

TEST(WebSocketSessionTest, FramesGoOutInOrderAndMessagesComeIn) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketPair pair(ChannelKind::kLive, handler, WebSocketLimits{});
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  for (int i = 0; i < 20; ++i) pair.session()->Send(Frame(std::to_string(i)));
  for (int i = 0; i < 20; ++i) {
    const auto read = pair.Read(5s);
    ASSERT_FALSE(read.error) << read.error.message();
    EXPECT_EQ(read.message, std::to_string(i));
  }
  pair.Write("first");
  pair.Write("second");
  ASSERT_TRUE(handler->WaitForMessages(2, 5s));
  EXPECT_EQ(handler->messages(), (std::vector<std::string>{"first", "second"}));
  EXPECT_EQ(pair.session()->dropped_frames(), 0u);
  EXPECT_FALSE(pair.session()->TakeResyncNeeded());
}

TEST(WebSocketSessionTest, ReadingPausesUntilTheHandlerIsDone) {
  // A handler that does not answer: the session stops reading after two.
  auto handler = std::make_shared<RecordingHandler>(/*answer_messages=*/false);
  WebSocketLimits limits;
  limits.max_messages_in_flight = 2;
  WebSocketPair pair(ChannelKind::kRobot, handler, limits, "/robot");
  for (int i = 0; i < 5; ++i) pair.Write("m" + std::to_string(i));
  ASSERT_TRUE(handler->WaitForMessages(2, 5s));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(handler->messages().size(), 2u);
  pair.session()->MessageDone();
  pair.session()->MessageDone();
  ASSERT_TRUE(handler->WaitForMessages(4, 5s));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(handler->messages().size(), 4u);
  // A grant raises the limit: the rest comes in without another answer.
  pair.session()->Grant(1 << 20, 8);
  ASSERT_TRUE(handler->WaitForMessages(5, 5s));
  EXPECT_EQ(handler->messages().back(), "m4");
}

TEST(WebSocketSessionTest, ASlowClientLosesStateFramesButNotAlarms) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits limits;
  limits.max_queued_frames = 4;
  WebSocketPair pair(ChannelKind::kLive, handler, limits);
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  // 32 MiB the client does not read: more than loopback's socket buffers
  // hold, so the session's queue fills and sheds.
  const std::string state(256 << 10, 's');
  for (int i = 0; i < 128; ++i) pair.session()->Send(Frame(state));
  pair.session()->Send(Frame("alarm"), /*must_deliver=*/true);
  ASSERT_TRUE(Eventually([&] { return pair.session()->dropped_frames() > 0; }));

  int state_frames = 0;
  for (;;) {
    const auto read = pair.Read(10s);
    ASSERT_FALSE(read.error) << read.error.message();
    if (read.message == "alarm") break;
    EXPECT_EQ(read.message.size(), state.size());
    ++state_frames;
  }
  EXPECT_EQ(state_frames + pair.session()->dropped_frames(), 128u);
  EXPECT_LT(state_frames, 128);
  // Asked once the alarm, queued last, is through: no frame is still being
  // queued (and maybe shed) behind the question.
  EXPECT_TRUE(pair.session()->TakeResyncNeeded());
  EXPECT_FALSE(pair.session()->TakeResyncNeeded());  // Taken once.
}

// Issue 26: a gas reading waited behind every robot state and tile queued
// for a slow dashboard. Urgent frames go ahead of queued state, behind the
// must-deliver frames queued before them, and are dropped last.
TEST(WebSocketSessionTest, UrgentFramesOvertakeQueuedStateButNotAlarms) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits limits;
  limits.max_queued_frames = 64;
  WebSocketPair pair(ChannelKind::kLive, handler, limits);
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  // More state than loopback's socket buffers hold: the rest queues.
  const std::string state(256 << 10, 's');
  for (int i = 0; i < 100; ++i) pair.session()->Send(Frame(state));
  pair.session()->Send(Frame("alarm 1"), /*must_deliver=*/true,
                       /*urgent=*/true);
  for (int i = 0; i < 4; ++i) pair.session()->Send(Frame(state));
  pair.session()->Send(Frame("gas 1"), false, /*urgent=*/true);
  pair.session()->Send(Frame("gas 2"), false, /*urgent=*/true);
  for (int i = 0; i < 4; ++i) pair.session()->Send(Frame(state));
  pair.session()->Send(Frame("last state"), /*must_deliver=*/true);
  ASSERT_TRUE(Eventually([&] { return pair.session()->dropped_frames() > 0; }));

  std::vector<std::string> small;  // In the order they came.
  int state_between = 0, state_after = 0;
  for (;;) {
    const auto read = pair.Read(10s);
    ASSERT_FALSE(read.error) << read.error.message();
    if (read.message.size() < 100) {
      small.push_back(read.message);
      if (read.message == "last state") break;
      continue;
    }
    if (small.size() == 1 || small.size() == 2) ++state_between;
    if (small.size() == 3) ++state_after;
  }
  // The alarm ahead of the state queued before it, then both readings,
  // with nothing between them although state was queued in between; the
  // state queued before them comes after.
  EXPECT_EQ(small, (std::vector<std::string>{"alarm 1", "gas 1", "gas 2",
                                             "last state"}));
  EXPECT_EQ(state_between, 0);
  EXPECT_GT(state_after, 8);
}

// A shared count takes the drops made before it was given and every one
// after, and outlives the session.
TEST(WebSocketSessionTest, DropsAreAddedToASharedCountThatOutlivesTheSession) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits limits;
  limits.max_queued_frames = 4;
  auto total = std::make_shared<std::atomic<uint64_t>>(5);  // Others' drops.
  uint64_t own = 0;
  {
    WebSocketPair pair(ChannelKind::kLive, handler, limits);
    ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
    const std::string state(256 << 10, 's');
    for (int i = 0; i < 64; ++i) pair.session()->Send(Frame(state));
    ASSERT_TRUE(
        Eventually([&] { return pair.session()->dropped_frames() > 0; }));
    pair.session()->CountDropsIn(total);
    pair.session()->CountDropsIn(total);  // Once is once.
    for (int i = 0; i < 64; ++i) pair.session()->Send(Frame(state));
    pair.session()->Send(Frame("alarm"), /*must_deliver=*/true);
    for (;;) {  // Read to the alarm: everything above is queued or shed.
      const auto read = pair.Read(10s);
      ASSERT_FALSE(read.error) << read.error.message();
      if (read.message == "alarm") break;
    }
    own = pair.session()->dropped_frames();
    EXPECT_GT(own, 0u);
    pair.ReleaseSession();
  }
  EXPECT_EQ(total->load(), 5 + own);
}

TEST(WebSocketSessionTest, AlarmsThatAloneOverflowTheQueueCloseTheClient) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits limits;
  limits.max_queued_frames = 4;
  WebSocketPair pair(ChannelKind::kLive, handler, limits);
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  const std::string alarm(256 << 10, 'a');
  for (int i = 0; i < 128; ++i) pair.session()->Send(Frame(alarm), true);
  // The client is cut off rather than silently missing an alarm.
  int received = 0;
  for (;;) {
    const auto read = pair.Read(10s);
    ASSERT_NE(read.error, boost::asio::error::timed_out);
    if (read.error) break;
    ++received;
  }
  EXPECT_LT(received, 128);
  EXPECT_EQ(pair.session()->dropped_frames(), 0u);
  EXPECT_TRUE(handler->WaitForClosed(5s));
}

TEST(WebSocketSessionTest, AMessageOverTheLimitClosesWith1009) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketLimits limits;
  limits.max_message_bytes = 1024;
  WebSocketPair pair(ChannelKind::kRobot, handler, limits, "/robot");
  pair.Write(std::string(1024, 'x'));  // At the limit: taken.
  ASSERT_TRUE(handler->WaitForMessages(1, 5s));
  pair.Write(std::string(4096, 'x'));
  const auto read = pair.Read(5s);
  EXPECT_EQ(read.error, websocket::error::closed) << read.error.message();
  EXPECT_EQ(pair.close_reason().code, websocket::close_code::too_big);
  EXPECT_TRUE(handler->WaitForClosed(5s));
  EXPECT_EQ(handler->messages().size(), 1u);
}

TEST(WebSocketSessionTest, CloseDeliversAlarmsFirstThenSaysWhy) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketPair pair(ChannelKind::kLive, handler, WebSocketLimits{});
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  pair.session()->Send(Frame("alarm"), true);
  pair.session()->Close(websocket::close_code::policy_error, "session ended");
  pair.session()->Send(Frame("after the close"), true);  // Not sent.
  auto read = pair.Read(5s);
  ASSERT_FALSE(read.error) << read.error.message();
  EXPECT_EQ(read.message, "alarm");
  read = pair.Read(5s);
  EXPECT_EQ(read.error, websocket::error::closed) << read.error.message();
  EXPECT_EQ(pair.close_reason().code, websocket::close_code::policy_error);
  EXPECT_EQ(pair.close_reason().reason, "session ended");
  EXPECT_TRUE(handler->WaitForClosed(5s));
}

TEST(WebSocketSessionTest, ALostClientIsReportedClosedOnce) {
  auto handler = std::make_shared<RecordingHandler>();
  WebSocketPair pair(ChannelKind::kRobot, handler, WebSocketLimits{}, "/robot");
  ASSERT_TRUE(Eventually([&] { return handler->opened() == 1; }));
  pair.DropClient();
  EXPECT_TRUE(handler->WaitForClosed(5s));
  pair.session()->Send(Frame("to nobody"));  // Harmless after the end.
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(handler->closed(), 1);
}

}  // namespace
}  // namespace canary::server
