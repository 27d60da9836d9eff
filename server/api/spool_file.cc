#include "server/api/spool_file.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <utility>

namespace canary::server {

std::optional<Error> SpoolFile::Create(std::string_view prefix) {
  Discard();
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
  const std::string where =
      ec ? std::string("the temporary directory") : dir.string();
  std::string path = (dir / (std::string(prefix) + "-XXXXXX")).string();
  const int fd = ec ? -1 : ::mkstemp(path.data());
  if (fd < 0) {
    return Error{"export_failed", "cannot create the export file in " + where};
  }
  ::close(fd);
  path_ = std::move(path);
  out_.open(path_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    Discard();
    return Error{"export_failed", "cannot open the export file in " + where};
  }
  return std::nullopt;
}

bool SpoolFile::Close() {
  out_.close();
  return !out_.fail();
}

std::string SpoolFile::HandOver() {
  out_.close();
  return std::exchange(path_, std::string());
}

void SpoolFile::Discard() {
  if (out_.is_open()) out_.close();
  if (path_.empty()) return;
  std::error_code ec;
  std::filesystem::remove(path_, ec);
  path_.clear();
}

}  // namespace canary::server
