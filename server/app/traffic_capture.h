// Appends robot-link frames to a JSON Lines file, one object per frame:
//   {"t":UNIX_S,"dir":"rx"|"tx","session":N,"text":"..."}            text
//   {"t":...,"dir":"rx","session":N,"binary_header":"...",
//    "blob_bytes":B,"frame_bytes":F}                                   binary
// so tests can validate real traffic against docs/schema/robot-link and
// operators can see what a robot really sent. Thread-safe; a write error is
// logged once and turns the capture off, never the station.
#ifndef CANARY_SERVER_APP_TRAFFIC_CAPTURE_H_
#define CANARY_SERVER_APP_TRAFFIC_CAPTURE_H_

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>

#include "common/mutex.h"
#include "common/result.h"
#include "common/thread_annotations.h"

namespace canary::server {

class TrafficCapture {
 public:
  static Result<std::unique_ptr<TrafficCapture>> Open(const std::string& path);

  void RecordText(bool from_robot, uint64_t session, std::string_view text);
  // 'frame' is the whole binary frame; only its header is recorded.
  void RecordBinary(uint64_t session, std::string_view frame);

 private:
  void Write(const std::string& line);
  Mutex mutex_;
  std::ofstream out_ CANARY_GUARDED_BY(mutex_);
  bool failed_ CANARY_GUARDED_BY(mutex_) = false;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_APP_TRAFFIC_CAPTURE_H_
