// A file an export is written to, a page per pipeline turn, before the
// HTTP session streams it (net::SpoolFileResponse): too large to hold in
// memory, and written between robot messages. Removed when this goes,
// unless handed over to the response (which removes it once sent).
#ifndef CANARY_SERVER_API_SPOOL_FILE_H_
#define CANARY_SERVER_API_SPOOL_FILE_H_

#include <fstream>
#include <optional>
#include <string>
#include <string_view>

#include "common/result.h"

namespace canary::server {

class SpoolFile {
 public:
  SpoolFile() = default;
  ~SpoolFile() { Discard(); }
  SpoolFile(const SpoolFile&) = delete;
  SpoolFile& operator=(const SpoolFile&) = delete;

  // Creates PREFIX-XXXXXX, new and private to this process, in the
  // system's temporary directory, open for writing. Error
  // "export_failed" if it cannot be made.
  std::optional<Error> Create(std::string_view prefix);
  std::ofstream& out() { return out_; }
  // Empty when none was made, or it was handed over or discarded.
  const std::string& path() const { return path_; }
  // Closes it; false if something could not be written (a full disk).
  bool Close();
  // The path, for the response that sends the file; it is the response's
  // to remove from now on.
  std::string HandOver();
  // Closes and removes it (nothing if handed over or never made).
  void Discard();

 private:
  std::string path_;
  std::ofstream out_;
};

}  // namespace canary::server

#endif  // CANARY_SERVER_API_SPOOL_FILE_H_
