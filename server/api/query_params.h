// Reading an API request's query string ("a=1&b=x").
#ifndef CANARY_SERVER_API_QUERY_PARAMS_H_
#define CANARY_SERVER_API_QUERY_PARAMS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "server/net/http_message.h"

namespace canary::server {

// What follows the '?' of the request's target ("" without one).
std::string QueryOf(const HttpRequest& request);
// The raw value of 'key': nullopt when absent, "" for "key" or "key=". Not
// percent-decoded.
std::optional<std::string_view> QueryValue(std::string_view query,
                                           std::string_view key);
// The raw value, or "" when absent.
std::string QueryString(std::string_view query, std::string_view key);
// A decimal integer of at most 12 digits; '*bad' set when it is something
// else; nullopt when absent (or bad).
std::optional<int64_t> QueryInt(std::string_view query, std::string_view key,
                                bool* bad);
// The value percent-decoded ("%3A" to ':', '+' to ' '); nullopt when absent
// or badly encoded.
std::optional<std::string> QueryDecoded(std::string_view query,
                                        std::string_view key);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_QUERY_PARAMS_H_
