#include "robot-link/client/outbox_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "robot-link/protocol/codec.h"

namespace canary::robot_link {
namespace {

Unexpected IoError(const std::string& what, const std::string& path) {
  return MakeError("io_error", what + " " + path + ": " + std::strerror(errno));
}

// Writes 'text' to 'path' through a temporary file and rename, so a crash
// leaves the old or the new content, never half of it.
Status WriteAtomically(const std::string& path, const std::string& text,
                       bool sync) {
  const std::string tmp = path + ".tmp";
  const int fd =
      ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) return IoError("cannot create", tmp);
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      return IoError("cannot write", tmp);
    }
    done += static_cast<std::size_t>(n);
  }
  if (sync && ::fsync(fd) != 0) {
    ::close(fd);
    return IoError("cannot sync", tmp);
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0)
    return IoError("cannot rename", tmp);
  if (sync) {
    // The rename itself is only durable once the directory is.
    const std::string dir = std::filesystem::path(path).parent_path().string();
    const int dfd = ::open(dir.empty() ? "." : dir.c_str(),
                           O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0) return IoError("cannot open", dir);
    const int rc = ::fsync(dfd);
    ::close(dfd);
    if (rc != 0) return IoError("cannot sync", dir);
  }
  return OkStatus();
}

std::optional<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

std::string NewBootId() {
  std::random_device rd;
  const uint64_t v = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  char buf[24];
  std::snprintf(buf, sizeof(buf), "b%016llx",
                static_cast<unsigned long long>(v));
  return buf;
}

Result<OutboxStore> OutboxStore::Open(const std::string& dir,
                                      const std::string& robot_id, bool fsync) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return MakeError("io_error", "cannot create " + dir + ": " + ec.message());
  }
  OutboxStore s;
  s.dir_ = dir;
  s.robot_id_ = robot_id;
  s.fsync_ = fsync;
  if (auto state = ReadFile(dir + "/state")) {
    std::istringstream in(*state);
    std::string key, value, stored_robot;
    while (in >> key >> value) {
      if (key == "robot") stored_robot = value;
      if (key == "boot_id") s.boot_id_ = value;
      if (key == "seq_reserved")
        s.reserved_ = std::strtoull(value.c_str(), nullptr, 10);
    }
    if (stored_robot != robot_id) {
      return MakeError("wrong_robot", "state directory " + dir +
                                          " belongs to robot '" + stored_robot +
                                          "', not '" + robot_id + "'");
    }
  }
  if (s.boot_id_.empty()) {
    s.boot_id_ = NewBootId();
    s.reserved_ = 0;
  }
  if (auto acked = ReadFile(dir + "/acked"))
    s.acked_ = std::strtoull(acked->c_str(), nullptr, 10);
  if (auto log = ReadFile(dir + "/outbox.log")) {
    std::istringstream in(*log);
    std::string line;
    while (std::getline(in, line)) {
      s.lines_in_log_++;
      // A torn last line (power cut mid-append) fails to decode: skipped.
      auto m = Decode(line);
      if (!m || m->envelope.robot != robot_id) {
        s.skipped_++;
        continue;
      }
      // An entry beyond the reservation means the state file went back
      // (restored, or its last write lost): trust the log.
      s.reserved_ = std::max(s.reserved_, m->envelope.seq);
      if (m->envelope.seq <= s.acked_) continue;
      if (!s.loaded_.empty() && m->envelope.seq <= s.loaded_.back().seq) {
        s.skipped_++;
        continue;
      }
      s.loaded_.push_back({m->envelope.seq,
                           std::holds_alternative<GasReading>(m->payload),
                           line});
    }
  }
  if (auto st = s.WriteState(); !st) return Unexpected{st.error()};
  // Start the log afresh with what is still pending, so it does not keep
  // growing across restarts.
  std::deque<OutboxEntry> pending(s.loaded_.begin(), s.loaded_.end());
  if (auto st = s.Rewrite(pending); !st) return Unexpected{st.error()};
  return s;
}

Status OutboxStore::WriteState() {
  return WriteAtomically(dir_ + "/state",
                         "robot " + robot_id_ + "\nboot_id " + boot_id_ +
                             "\nseq_reserved " + std::to_string(reserved_) +
                             "\n",
                         /*sync=*/true);
}

Status OutboxStore::Reserve(uint64_t seq) {
  if (seq <= reserved_) return OkStatus();
  reserved_ = seq;
  return WriteState();
}

Status OutboxStore::Append(const OutboxEntry& entry) {
  const std::string path = dir_ + "/outbox.log";
  const int fd =
      ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  if (fd < 0) return IoError("cannot open", path);
  const off_t old_size = ::lseek(fd, 0, SEEK_END);
  std::string line = entry.frame;
  line.push_back('\n');
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // Take back a partial line, or the next append would share it and
      // both would be unreadable after a restart.
      const int saved_errno = errno;
      if (old_size >= 0 && ::ftruncate(fd, old_size) != 0) {
        // Nothing more to do: the error below is the one that matters.
      }
      ::close(fd);
      errno = saved_errno;
      return IoError("cannot append to", path);
    }
    done += static_cast<std::size_t>(n);
  }
  if (fsync_ && ::fdatasync(fd) != 0) {
    ::close(fd);
    return IoError("cannot sync", path);
  }
  ::close(fd);
  lines_in_log_++;
  return OkStatus();
}

Status OutboxStore::Acked(uint64_t seq,
                          const std::deque<OutboxEntry>& pending) {
  if (seq <= acked_) return OkStatus();
  acked_ = seq;
  if (auto st = WriteAtomically(dir_ + "/acked", std::to_string(seq) + "\n",
                                /*sync=*/false);
      !st) {
    return st;
  }
  if (lines_in_log_ > 1024 && lines_in_log_ > 2 * pending.size())
    return Rewrite(pending);
  return OkStatus();
}

Status OutboxStore::Rewrite(const std::deque<OutboxEntry>& pending) {
  std::string text;
  for (const auto& e : pending) {
    text += e.frame;
    text.push_back('\n');
  }
  if (auto st = WriteAtomically(dir_ + "/outbox.log", text, fsync_); !st)
    return st;
  lines_in_log_ = pending.size();
  return OkStatus();
}

}  // namespace canary::robot_link
