#include "common/command_state.h"

#include <gtest/gtest.h>

namespace canary {
namespace {

TEST(CommandStateTest, EveryStateHasANameThatParsesBack) {
  for (int s = 0; s <= static_cast<int>(CommandState::kSent); ++s) {
    const auto state = static_cast<CommandState>(s);
    const auto name = CommandStateName(state);
    EXPECT_FALSE(name.empty());
    EXPECT_EQ(ParseCommandState(name), state) << name;
  }
  EXPECT_EQ(CommandStateName(CommandState::kCancelled), "cancelled");
  EXPECT_EQ(ParseCommandState("Done"), std::nullopt);
  EXPECT_EQ(ParseCommandState(""), std::nullopt);
  EXPECT_EQ(ParseCommandState("sent "), std::nullopt);
}

TEST(CommandStateTest, OnlyAnsweredOrExpiredCommandsAreFinal) {
  EXPECT_FALSE(IsFinal(CommandState::kSent));
  EXPECT_FALSE(IsFinal(CommandState::kAccepted));
  EXPECT_FALSE(IsFinal(CommandState::kRunning));
  EXPECT_TRUE(IsFinal(CommandState::kRejected));
  EXPECT_TRUE(IsFinal(CommandState::kDone));
  EXPECT_TRUE(IsFinal(CommandState::kFailed));
  EXPECT_TRUE(IsFinal(CommandState::kCancelled));
  EXPECT_TRUE(IsFinal(CommandState::kTimeout));
}

}  // namespace
}  // namespace canary
