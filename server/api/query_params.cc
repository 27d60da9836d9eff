#include "server/api/query_params.h"

namespace canary::server {

std::string QueryOf(const HttpRequest& request) {
  const std::string_view target(request.target().data(),
                                request.target().size());
  const auto q = target.find('?');
  return q == std::string_view::npos ? "" : std::string(target.substr(q + 1));
}

std::optional<std::string_view> QueryValue(std::string_view query,
                                           std::string_view key) {
  std::size_t pos = 0;
  while (pos <= query.size()) {
    const auto amp = query.find('&', pos);
    const std::string_view part =
        query.substr(pos, amp == std::string_view::npos ? std::string_view::npos
                                                        : amp - pos);
    const auto eq = part.find('=');
    if (part.substr(0, eq) == key)
      return eq == std::string_view::npos ? "" : part.substr(eq + 1);
    if (amp == std::string_view::npos) break;
    pos = amp + 1;
  }
  return std::nullopt;
}

std::string QueryString(std::string_view query, std::string_view key) {
  return std::string(QueryValue(query, key).value_or(""));
}

std::optional<int64_t> QueryInt(std::string_view query, std::string_view key,
                                bool* bad) {
  const auto v = QueryValue(query, key);
  if (!v) return std::nullopt;
  if (v->empty() || v->size() > 12 ||
      v->find_first_not_of("0123456789") != std::string_view::npos) {
    *bad = true;
    return std::nullopt;
  }
  return std::stoll(std::string(*v));
}

std::optional<std::string> QueryDecoded(std::string_view query,
                                        std::string_view key) {
  const auto raw = QueryValue(query, key);
  if (!raw) return std::nullopt;
  std::string out;
  for (std::size_t i = 0; i < raw->size(); ++i) {
    const char c = (*raw)[i];
    if (c == '+') {
      out += ' ';
    } else if (c == '%') {
      if (i + 2 >= raw->size()) return std::nullopt;
      auto hex = [](char h) -> int {
        if (h >= '0' && h <= '9') return h - '0';
        if (h >= 'a' && h <= 'f') return h - 'a' + 10;
        if (h >= 'A' && h <= 'F') return h - 'A' + 10;
        return -1;
      };
      const int hi = hex((*raw)[i + 1]), lo = hex((*raw)[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace canary::server
