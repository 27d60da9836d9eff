// For the tests of services that only read the site frame: its tie at a
// fixed origin, and a SiteFrameService's hooks that do nothing.
#ifndef CANARY_SERVER_CORE_TESTING_SITE_FRAME_H_
#define CANARY_SERVER_CORE_TESTING_SITE_FRAME_H_

#include <optional>
#include <string>

#include "common/geo/local_frame.h"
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

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_CORE_TESTING_SITE_FRAME_H_
