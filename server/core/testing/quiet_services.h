// For the tests of services that only read the site frame or record
// commands: the frame's tie at a fixed origin, and SiteFrameService's and
// CommandTracker's hooks that do nothing (a command is never delivered).
#ifndef CANARY_SERVER_CORE_TESTING_QUIET_SERVICES_H_
#define CANARY_SERVER_CORE_TESTING_QUIET_SERVICES_H_

#include <optional>
#include <string>

#include "common/geo/local_frame.h"
#include "server/core/command_tracker.h"
#include "server/core/site_frame_service.h"

namespace canary::server::testing {

// Freiberg's mine, 400 m up, heading 0.
inline geo::LocalFrame TestSiteFrame() {
  return geo::LocalFrame::Create({{50.9296, 13.34, 400.0}, 0.0}).value();
}

inline SiteFrameService::Hooks NoSiteFrameHooks() {
  return {[](const std::string&, double) {
            return std::optional<mapping::Pose2D>{};
          },
          [](const geo::LocalFrame&) {}, [] {}, [] {},
          [](const std::string&) {}};
}

inline CommandTracker::Hooks NoCommandHooks() {
  return {[](const storage::CommandRecord&) { return false; },
          [](const storage::CommandRecord&) {}, [](const std::string&) {}};
}

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_CORE_TESTING_QUIET_SERVICES_H_
