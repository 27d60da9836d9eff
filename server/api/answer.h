#ifndef CANARY_SERVER_API_ANSWER_H_
#define CANARY_SERVER_API_ANSWER_H_

// The one place where an exception thrown while answering an API request
// becomes an answer: a 500 "internal" to the client, the failure in the log
// with what was being done, and the station goes on (no exception leaves a
// handler). Any thread.

#include <functional>
#include <string_view>

#include "server/net/http_message.h"

namespace canary::server {

using Respond = std::function<void(HttpResponse)>;

// 500 "internal", "internal error", in HTTP/1.'version'.
HttpResponse InternalError(unsigned version);

// Runs 'work' (which answers through 'respond' itself); if it throws, logs
// "<what> failed: ..." and answers InternalError(version). 'work' must not
// have answered before it threw.
void AnswerOrFail(std::string_view what, unsigned version,
                  const Respond& respond, const std::function<void()>& work);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_ANSWER_H_
