// Shared by the fuzz targets: report a broken invariant with the bytes that
// broke it, then abort so libFuzzer saves the input.
#ifndef CANARY_TESTS_FUZZ_FUZZ_CHECK_H_
#define CANARY_TESTS_FUZZ_FUZZ_CHECK_H_

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace canary::fuzz {

// Prints at most 2,000 bytes, non-printable ones escaped (binary frames).
inline void PrintEscaped(const char* label, std::string_view bytes) {
  std::fprintf(stderr, "%s (%zu bytes): ", label, bytes.size());
  const std::size_t n = bytes.size() < 2000 ? bytes.size() : 2000;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(bytes[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      std::fputc(c, stderr);
    } else {
      std::fprintf(stderr, "\\x%02x", c);
    }
  }
  std::fprintf(stderr, "%s\n", n < bytes.size() ? "..." : "");
}

[[noreturn]] inline void Fail(const char* what, std::string_view a = {},
                              std::string_view b = {}) {
  std::fprintf(stderr, "\n*** fuzz invariant broken: %s\n", what);
  if (!a.empty()) PrintEscaped("first ", a);
  if (!b.empty()) PrintEscaped("second", b);
  std::abort();
}

}  // namespace canary::fuzz

#endif  // CANARY_TESTS_FUZZ_FUZZ_CHECK_H_
