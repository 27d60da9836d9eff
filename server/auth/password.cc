#include "server/auth/password.h"

#include <sodium.h>

namespace canary::server {
namespace {

bool SodiumReady() {
  static const bool ready = sodium_init() >= 0;
  return ready;
}

}  // namespace

Status CheckPasswordPolicy(std::string_view password) {
  if (password.size() < kMinPasswordBytes) {
    return MakeError("weak_password", "a password needs at least " +
                                          std::to_string(kMinPasswordBytes) +
                                          " characters");
  }
  if (password.size() > kMaxPasswordBytes) {
    return MakeError("weak_password", "a password may have at most " +
                                          std::to_string(kMaxPasswordBytes) +
                                          " bytes");
  }
  for (const unsigned char c : password) {
    if (c < 0x20 || c == 0x7f)
      return MakeError("weak_password", "no control characters in passwords");
  }
  return OkStatus();
}

Result<std::string> HashPassword(std::string_view password) {
  if (!SodiumReady()) return MakeError("crypto", "libsodium failed to start");
  char out[crypto_pwhash_STRBYTES];
  if (crypto_pwhash_str_alg(out, password.data(), password.size(),
                            crypto_pwhash_OPSLIMIT_INTERACTIVE,
                            crypto_pwhash_MEMLIMIT_INTERACTIVE,
                            crypto_pwhash_ALG_ARGON2ID13) != 0) {
    return MakeError("crypto", "out of memory hashing a password");
  }
  return std::string(out);
}

bool VerifyPassword(const std::string& encoded_hash,
                    std::string_view password) {
  if (!SodiumReady() || encoded_hash.empty() ||
      encoded_hash.size() >= crypto_pwhash_STRBYTES) {
    return false;
  }
  return crypto_pwhash_str_verify(encoded_hash.c_str(), password.data(),
                                  password.size()) == 0;
}

const std::string& DummyPasswordHash() {
  static const std::string hash = [] {
    auto h = HashPassword("canary-no-such-user-password");
    return h ? *h : std::string();
  }();
  return hash;
}

}  // namespace canary::server
