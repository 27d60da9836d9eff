#include "server/api/answer.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace canary::server {
namespace {

namespace http = boost::beast::http;

TEST(AnswerOrFailTest, AnAnswerGoesThroughUntouched) {
  std::vector<HttpResponse> answers;
  AnswerOrFail(
      "test", 11, [&](HttpResponse r) { answers.push_back(r); },
      [&] {
        answers.push_back(
            ErrorResponse(http::status::conflict, "busy", "later", 11, true));
      });
  ASSERT_EQ(answers.size(), 1u);
  EXPECT_EQ(answers[0].result(), http::status::conflict);
}

TEST(AnswerOrFailTest, WhatAHandlerThrowsBecomesOneInternalError) {
  for (int kind = 0; kind < 2; ++kind) {
    std::vector<HttpResponse> answers;
    const Respond respond = [&](HttpResponse r) { answers.push_back(r); };
    EXPECT_NO_THROW(AnswerOrFail("test", 10, respond, [&] {
      if (kind == 0) throw std::runtime_error("disk on fire");
      throw 42;  // Not even a std::exception.
    }));
    ASSERT_EQ(answers.size(), 1u);
    EXPECT_EQ(answers[0].result(), http::status::internal_server_error);
    EXPECT_EQ(answers[0].version(), 10u);
    EXPECT_NE(answers[0].body().find("\"internal\""), std::string::npos);
    // What was thrown stays in the log, not in the answer.
    EXPECT_EQ(answers[0].body().find("disk on fire"), std::string::npos);
  }
}

TEST(AnswerOrFailTest, AnAnswerThatFailsTooNeverThrowsOut) {
  int tries = 0;
  EXPECT_NO_THROW(AnswerOrFail(
      "test", 11,
      [&](HttpResponse) {
        tries++;
        throw std::runtime_error("session gone");
      },
      [] { throw std::runtime_error("handler failed"); }));
  EXPECT_EQ(tries, 1);
}

}  // namespace
}  // namespace canary::server
