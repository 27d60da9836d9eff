// For the link's tests: the frames a handler sent, as (link id, text), and
// one string field of each sent to one link.
#ifndef CANARY_SERVER_LINK_TESTING_SENT_FRAMES_H_
#define CANARY_SERVER_LINK_TESTING_SENT_FRAMES_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace canary::server::testing {

using SentFrames = std::vector<std::pair<uint64_t, std::string>>;

// The value of the string field 'key' ("type", "code") of each frame sent
// to link 'id' that has one, in order. The station's frames are compact
// JSON, so the field reads as "key":"value".
inline std::vector<std::string> FieldOfEach(const SentFrames& sent, uint64_t id,
                                            const std::string& key) {
  const std::string start = "\"" + key + "\":\"";
  std::vector<std::string> values;
  for (const auto& [to, frame] : sent) {
    const auto at = frame.find(start);
    if (to != id || at == std::string::npos) continue;
    const auto from = at + start.size();
    values.push_back(frame.substr(from, frame.find('"', from) - from));
  }
  return values;
}

}  // namespace canary::server::testing

#endif  // CANARY_SERVER_LINK_TESTING_SENT_FRAMES_H_
