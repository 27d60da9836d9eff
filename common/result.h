// A small Result<T> shaped like C++23 std::expected, so it can be swapped for
// it later. Errors carry a stable machine-readable code and a human message.
#ifndef CANARY_COMMON_RESULT_H_
#define CANARY_COMMON_RESULT_H_

#include <string>
#include <utility>
#include <variant>

namespace canary {

struct Error {
  std::string
      code;  // Stable, snake_case, e.g. "bad_json"; counted and sent to peers.
  std::string message;  // For humans; may change between versions.
};

// Tag to construct an error Result, like std::unexpected.
struct Unexpected {
  Error error;
};
inline Unexpected MakeError(std::string code, std::string message) {
  return Unexpected{Error{std::move(code), std::move(message)}};
}

template <typename T>
class Result {
 public:
  Result(T value)
      : state_(std::move(value)) {}  // NOLINT: implicit like expected.
  Result(Unexpected e) : state_(std::move(e.error)) {}  // NOLINT

  bool has_value() const { return state_.index() == 0; }
  explicit operator bool() const { return has_value(); }
  T& value() & { return std::get<0>(state_); }
  const T& value() const& { return std::get<0>(state_); }
  T&& value() && { return std::get<0>(std::move(state_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  const Error& error() const { return std::get<1>(state_); }
  template <typename U>
  T value_or(U&& fallback) const& {
    return has_value() ? value() : static_cast<T>(std::forward<U>(fallback));
  }

 private:
  std::variant<T, Error> state_;
};

// Result<void> equivalent.
struct Ok {};
using Status = Result<Ok>;
inline Status OkStatus() { return Ok{}; }

}  // namespace canary

#endif  // CANARY_COMMON_RESULT_H_
