#include "server/auth/password.h"

#include <sodium.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <unordered_set>

namespace canary::server {
namespace {

// Debian's copies (scripts/setup installs both packages).
constexpr const char* kListFiles[] = {
    "/usr/share/john/password.lst",    // john-data: common passwords.
    "/usr/share/dict/cracklib-small",  // cracklib-runtime: words.
};

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

struct Lists {
  PasswordLists info;
  std::unordered_set<std::string> words;  // Lower case.
};

const Lists& LoadLists() {
  static const Lists lists = [] {
    Lists l;
    for (const char* path : kListFiles) {
      std::ifstream in(path);
      if (!in) {
        l.info.missing.emplace_back(path);
        continue;
      }
      std::string line;
      while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty() || line.rfind("#!comment:", 0) == 0) continue;
        l.words.insert(Lower(line));
      }
    }
    l.info.entries = l.words.size();
    return l;
  }();
  return lists;
}

// "P@ssw0rd" -> "password": the substitutions guessers try first.
std::string Unleet(std::string s) {
  for (char& c : s) {
    switch (c) {
      case '@':
      case '4':
        c = 'a';
        break;
      case '3':
        c = 'e';
        break;
      case '1':
      case '!':
      case '|':
        c = 'i';
        break;
      case '0':
        c = 'o';
        break;
      case '$':
      case '5':
        c = 's';
        break;
      case '7':
        c = 't';
        break;
      default:
        break;
    }
  }
  return s;
}

// Without the digits, symbols and spaces at either end ("!!password12" ->
// "password"), lower case.
std::string Core(std::string_view password) {
  const auto is_letter = [](char c) {
    return std::isalpha(static_cast<unsigned char>(c)) != 0 ||
           static_cast<unsigned char>(c) >= 0x80;
  };
  std::size_t b = 0, e = password.size();
  while (b < e && !is_letter(password[b])) ++b;
  while (e > b && !is_letter(password[e - 1])) --e;
  return Lower(password.substr(b, e - b));
}

// Made of its first 1..4 characters repeated.
bool Repeats(std::string_view s) {
  for (std::size_t p = 1; p <= 4 && 2 * p <= s.size(); ++p) {
    bool all = true;
    for (std::size_t i = p; i < s.size() && all; ++i) all = s[i] == s[i % p];
    if (all) return true;
  }
  return false;
}

// Each character one up (or one down) from the last, digits wrapping
// ("7890", "3210987").
bool Runs(std::string_view s) {
  if (s.size() < 3) return false;
  for (const int step : {1, -1}) {
    bool all = true;
    for (std::size_t i = 1; i < s.size() && all; ++i) {
      const int a = static_cast<unsigned char>(s[i - 1]);
      const int b = static_cast<unsigned char>(s[i]);
      const bool digits = std::isdigit(a) && std::isdigit(b);
      all = digits ? (b - '0') == ((a - '0' + step + 10) % 10) : b == a + step;
    }
    if (all) return true;
  }
  return false;
}

bool MadeOf(const std::string& s, const std::string& word) {
  if (word.empty() || s.empty() || s.size() % word.size() != 0) return false;
  for (std::size_t i = 0; i < s.size(); i += word.size())
    if (s.compare(i, word.size(), word) != 0) return false;
  return true;
}

bool SodiumReady() {
  static const bool ready = sodium_init() >= 0;
  return ready;
}

}  // namespace

Status CheckPasswordPolicy(std::string_view password,
                           const std::vector<std::string>& context) {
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
  const std::string lower = Lower(password);
  if (Repeats(lower) || Runs(lower)) {
    return MakeError("weak_password",
                     "a password must not be one character or a short group "
                     "repeated, or a run like 1234567890 or abcdefghij");
  }
  const Lists& lists = LoadLists();
  const std::string core = Core(password);
  for (const std::string& candidate :
       {lower, core, Unleet(lower), Core(Unleet(lower)), Unleet(core)}) {
    // A core of a few letters among many digits and symbols is not a word
    // a guesser starts from (cracklib's list has single letters).
    const bool meaningful =
        candidate.size() >= 4 || candidate.size() == lower.size();
    if (meaningful && lists.words.contains(candidate)) {
      return MakeError("weak_password",
                       "that password is a common one or a dictionary word "
                       "(with digits or symbols around it, or letters swapped "
                       "for look-alikes): guessers try those first");
    }
  }
  std::vector<std::string> words = {"canary"};
  for (const auto& c : context)
    if (c.size() >= 3) words.push_back(Lower(c));
  for (const std::string& w : words) {
    const bool named =
        MadeOf(core, w) || MadeOf(Unleet(core), w) ||
        core == std::string(w.rbegin(), w.rend()) ||
        (lower.find(w) != std::string::npos && 2 * w.size() >= lower.size());
    if (named) {
      return MakeError("weak_password",
                       "a password must not be made of the account's name or "
                       "the station's");
    }
  }
  return OkStatus();
}

const PasswordLists& LoadedPasswordLists() { return LoadLists().info; }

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
