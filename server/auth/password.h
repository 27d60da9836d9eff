// Operator passwords: Argon2id hashes (libsodium's crypto_pwhash_str, with
// its "interactive" cost: 2 passes over 64 MiB, about 0.1 s here) and the
// policy a new password must meet.
#ifndef CANARY_SERVER_AUTH_PASSWORD_H_
#define CANARY_SERVER_AUTH_PASSWORD_H_

#include <string>
#include <string_view>
#include <vector>

#include "common/result.h"

namespace canary::server {

inline constexpr std::size_t kMinPasswordBytes = 10;
inline constexpr std::size_t kMaxPasswordBytes = 128;

// NIST SP 800-63B § 5.1.1.2: length within [kMinPasswordBytes,
// kMaxPasswordBytes], no control characters, and not one a guesser tries
// first: on the list of common passwords (John the Ripper's, Debian's
// john-data) or a dictionary word (cracklib's, Debian's cracklib-runtime),
// either one also with digits or symbols around it or in leetspeak
// ("P@ssw0rd!23"); one character or a short group repeated ("aaaaaaaaaa",
// "abcabcabca"); a run ("1234567890", "zyxwvutsrq"); or made of a context
// word: 'context' (the account's name) and "canary". No composition rules
// (the standard advises against them). Error "weak_password" says which
// rule failed. Cost: O(length); the lists are read once per process.
Status CheckPasswordPolicy(std::string_view password,
                           const std::vector<std::string>& context = {});

// The lists CheckPasswordPolicy uses, for the start-up log: how many
// entries, and the files that were missing (the policy is then weaker).
struct PasswordLists {
  std::size_t entries = 0;
  std::vector<std::string> missing;
};
const PasswordLists& LoadedPasswordLists();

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
