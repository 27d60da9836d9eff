// Operator passwords: Argon2id hashes (libsodium's crypto_pwhash_str, with
// its "interactive" cost: 2 passes over 64 MiB, about 0.1 s here) and the
// policy a new password must meet.
#ifndef CANARY_SERVER_AUTH_PASSWORD_H_
#define CANARY_SERVER_AUTH_PASSWORD_H_

#include <string>
#include <string_view>

#include "common/result.h"

namespace canary::server {

inline constexpr std::size_t kMinPasswordBytes = 10;
inline constexpr std::size_t kMaxPasswordBytes = 128;

// Length within [kMinPasswordBytes, kMaxPasswordBytes], no control
// characters. Error "weak_password" says which rule failed.
Status CheckPasswordPolicy(std::string_view password);

// The encoded hash ("$argon2id$v=19$m=65536,t=2,p=1$salt$hash"). Slow and
// memory hungry on purpose: never call it on a network thread.
Result<std::string> HashPassword(std::string_view password);

// Whether 'password' matches 'encoded_hash'. As slow as HashPassword; false
// for a malformed hash.
bool VerifyPassword(const std::string& encoded_hash, std::string_view password);

// A hash that matches no password, for equalizing the time a login for an
// unknown user takes.
const std::string& DummyPasswordHash();

}  // namespace canary::server

#endif  // CANARY_SERVER_AUTH_PASSWORD_H_
