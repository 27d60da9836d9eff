// Secrets for robot authentication: random tokens, their SHA-256 (what the
// station stores) and a comparison that takes the same time wherever the
// inputs differ.
#ifndef CANARY_COMMON_SECURITY_TOKEN_H_
#define CANARY_COMMON_SECURITY_TOKEN_H_

#include <string>
#include <string_view>

#include "common/result.h"

namespace canary::security {

// 32 random bytes from the operating system's CSPRNG as 64 hex digits.
// A token this long needs no slow password hash: guessing 2^256 is hopeless.
Result<std::string> GenerateToken();

// SHA-256 of 'text' as 64 lowercase hex digits.
std::string Sha256Hex(std::string_view text);

// Compares in time that depends only on the lengths.
bool ConstantTimeEquals(std::string_view a, std::string_view b);

}  // namespace canary::security

#endif  // CANARY_COMMON_SECURITY_TOKEN_H_
