#include "server/api/answer.h"

#include <exception>
#include <string>

#include "common/logging.h"

namespace canary::server {

HttpResponse InternalError(unsigned version) {
  return ErrorResponse(boost::beast::http::status::internal_server_error,
                       "internal", "internal error", version, false);
}

void AnswerOrFail(std::string_view what, unsigned version,
                  const Respond& respond, const std::function<void()>& work) {
  try {
    work();
    return;
  } catch (const std::exception& e) {
    CANARY_LOG(Error) << what << " failed: " << e.what();
  } catch (...) {
    CANARY_LOG(Error) << what << " failed";
  }
  // Answering may throw too (a closed session, memory): never out of here.
  try {
    respond(InternalError(version));
  } catch (const std::exception& e) {
    CANARY_LOG(Error) << what << ": the error answer failed too: " << e.what();
  } catch (...) {
    CANARY_LOG(Error) << what << ": the error answer failed too";
  }
}

}  // namespace canary::server
