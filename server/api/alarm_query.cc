#include "server/api/alarm_query.h"

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/time.h"

namespace canary::server {
namespace {

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decoding, '+' as a space; nullopt on a broken escape.
std::optional<std::string> Decode(std::string_view in) {
  std::string out;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '+') {
      out.push_back(' ');
    } else if (in[i] == '%') {
      if (i + 2 >= in.size()) return std::nullopt;
      const int hi = HexDigit(in[i + 1]);
      const int lo = HexDigit(in[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out.push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else {
      out.push_back(in[i]);
    }
  }
  return out;
}

Unexpected Bad(const std::string& key, const std::string& why) {
  return MakeError("bad_parameter", key + " " + why);
}

bool AllOf(const std::string& s, std::string_view allowed_extra) {
  for (char c : s) {
    const bool alnum = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                       (c >= '0' && c <= '9');
    if (!alnum && allowed_extra.find(c) == std::string_view::npos) return false;
  }
  return true;
}

std::optional<int64_t> Integer(const std::string& s, int64_t min, int64_t max) {
  if (s.empty() || s.size() > 12 ||
      s.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  const int64_t v = std::stoll(s);
  if (v < min || v > max) return std::nullopt;
  return v;
}

}  // namespace

Result<storage::AlarmQuery> ParseAlarmQuery(std::string_view query,
                                            const AlarmQueryOptions& options) {
  storage::AlarmQuery q;
  std::size_t pos = 0;
  std::vector<std::string> seen;
  while (pos < query.size()) {
    std::size_t amp = query.find('&', pos);
    if (amp == std::string_view::npos) amp = query.size();
    const std::string_view part = query.substr(pos, amp - pos);
    pos = amp + 1;
    if (part.empty()) continue;
    const std::size_t eq = part.find('=');
    const auto key_decoded = Decode(part.substr(0, eq));
    const auto value_decoded =
        Decode(eq == std::string_view::npos ? std::string_view()
                                            : part.substr(eq + 1));
    if (!key_decoded || !value_decoded) {
      return MakeError("bad_parameter", "broken percent escape in the query");
    }
    const std::string& key = *key_decoded;
    const std::string& v = *value_decoded;
    for (const std::string& k : seen) {
      if (k == key) return Bad(key, "is given twice");
    }
    seen.push_back(key);
    bool other = false;
    for (std::string_view k : options.other_keys) other = other || k == key;
    if (other) continue;
    if (!options.paging && (key == "limit" || key == "offset")) {
      return MakeError("unknown_parameter",
                       key + " does not apply here: an export has every match");
    }
    if (key == "limit") {
      const auto n = Integer(v, 1, 1000);
      if (!n) return Bad(key, "must be 1..1000");
      q.limit = *n;
    } else if (key == "offset") {
      const auto n = Integer(v, 0, 1'000'000'000'000);
      if (!n) return Bad(key, "must be a non-negative integer");
      q.offset = *n;
    } else if (key == "from" || key == "to") {
      const auto t = ParseIso8601(v);
      if (!t) {
        return Bad(key,
                   "must be an ISO 8601 UTC time like 2026-12-20T08:00:00Z");
      }
      (key == "from" ? q.from : q.to) = *t;
    } else if (key == "gas") {
      if (v.empty() || v.size() > 16 || !AllOf(v, "")) {
        return Bad(key, "must be a gas name like H2S");
      }
      q.gas = v;
    } else if (key == "level") {
      if (v != "A1" && v != "A2" && v != "IDLH") {
        return Bad(key, "must be A1, A2 or IDLH");
      }
      q.level = v;
    } else if (key == "robot") {
      if (v.empty() || v.size() > 64 || !AllOf(v, "-_.")) {
        return Bad(key, "must be a robot id");
      }
      q.robot = v;
    } else if (key == "source") {
      if (v != "station" && v != "robot") {
        return Bad(key, "must be station or robot");
      }
      q.source = v;
    } else if (key == "state") {
      if (const auto state = storage::ParseAlarmState(v)) {
        q.state = *state;
      } else if (v == "acknowledged" || v == "unacknowledged") {
        q.acknowledged = v == "acknowledged";
      } else {
        return Bad(key,
                   "must be active, cleared, acknowledged or unacknowledged");
      }
    } else if (key == "bbox") {
      double c[4];
      const char* p = v.c_str();
      for (int i = 0; i < 4; ++i) {
        char* end = nullptr;
        c[i] = std::strtod(p, &end);
        const char expected = i < 3 ? ',' : '\0';
        if (end == p || *end != expected || !std::isfinite(c[i])) {
          return Bad(key, "must be min_x,min_y,max_x,max_y in metres");
        }
        p = end + (i < 3 ? 1 : 0);
      }
      if (c[0] > c[2] || c[1] > c[3]) {
        return Bad(key, "has a minimum above its maximum");
      }
      q.box = storage::AlarmQuery::Box{c[0], c[1], c[2], c[3]};
    } else {
      return MakeError("unknown_parameter",
                       "unknown parameter '" + key +
                           "' (limit, offset, from, to, gas, level, robot, "
                           "source, state, bbox)");
    }
  }
  if (q.from && q.to && *q.to <= *q.from) {
    return Bad("to", "must be after from");
  }
  return q;
}

}  // namespace canary::server
