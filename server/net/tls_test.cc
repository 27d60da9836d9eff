#include "server/net/tls.h"

#include <gtest/gtest.h>
#include <openssl/ssl.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace canary::server {
namespace {

namespace fs = std::filesystem;

class TlsContextTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/canary-tls-XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// The ciphers 'ctx' would agree to over TLS 1.2 (OpenSSL's static
// descriptions, valid for the process).
std::vector<const SSL_CIPHER*> Tls12Ciphers(SSL_CTX* ctx) {
  std::unique_ptr<SSL, decltype(&SSL_free)> ssl(SSL_new(ctx), SSL_free);
  std::vector<const SSL_CIPHER*> out;
  STACK_OF(SSL_CIPHER)* list = SSL_get_ciphers(ssl.get());
  for (int i = 0; i < sk_SSL_CIPHER_num(list); ++i) {
    const SSL_CIPHER* c = sk_SSL_CIPHER_value(list, i);
    if (std::string(SSL_CIPHER_get_version(c)) != "TLSv1.3") out.push_back(c);
  }
  return out;
}

TEST_F(TlsContextTest, Tls12OffersOnlyForwardSecretAeadCiphers) {
  const std::string cert = (dir_ / "cert.pem").string();
  const std::string key = (dir_ / "key.pem").string();
  ASSERT_TRUE(CreateSelfSignedCertificate(cert, key, {"127.0.0.1"}));
  auto ctx = MakeTlsContext(cert, key);
  ASSERT_TRUE(ctx) << ctx.error().message;
  SSL_CTX* native = (*ctx)->native_handle();
  const auto tls12 = Tls12Ciphers(native);
  ASSERT_FALSE(tls12.empty());
  std::vector<std::string> names;
  for (const SSL_CIPHER* c : tls12) {
    const std::string name = SSL_CIPHER_get_name(c);
    // RSA key exchange has no forward secrecy; CBC with SHA-1 MACs is what
    // Lucky 13 and its kin attack.
    EXPECT_EQ(SSL_CIPHER_get_kx_nid(c), NID_kx_ecdhe) << name;
    EXPECT_EQ(SSL_CIPHER_is_aead(c), 1) << name;
    names.push_back(name);
  }
  for (const char* weak : {"AES128-SHA", "AES256-SHA", "ECDHE-ECDSA-AES128-SHA",
                           "ECDHE-RSA-AES256-SHA384", "AES128-GCM-SHA256"}) {
    EXPECT_EQ(std::find(names.begin(), names.end(), weak), names.end()) << weak;
  }
  EXPECT_NE(std::find(names.begin(), names.end(),
                      std::string("ECDHE-ECDSA-AES128-GCM-SHA256")),
            names.end());
}

}  // namespace
}  // namespace canary::server
