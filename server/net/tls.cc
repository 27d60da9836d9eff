#include "server/net/tls.h"

#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>

#include <boost/asio/ip/address.hpp>
#include <cstdio>
#include <filesystem>

namespace canary::server {
namespace {

std::string OpenSslError() {
  const unsigned long e = ERR_get_error();
  if (e == 0) return "unknown OpenSSL error";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof(buf));
  return buf;
}

// Mozilla's "intermediate" profile (ssl-config.mozilla.org, v5.7) for TLS
// 1.2: forward-secret ECDHE with AEAD ciphers only, so no RSA key exchange
// and no CBC. Its DHE suites are left out: the station configures no DH
// parameters, so OpenSSL could not use them anyway. TLS 1.3's own suites
// (OpenSSL's defaults) are all in the profile.
constexpr char kTls12Ciphers[] =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:"
    "ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:"
    "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";
constexpr char kGroups[] = "X25519:prime256v1:secp384r1";

struct FileCloser {
  void operator()(FILE* f) const {
    if (f != nullptr) std::fclose(f);
  }
};
using File = std::unique_ptr<FILE, FileCloser>;

}  // namespace

Result<std::shared_ptr<boost::asio::ssl::context>> MakeTlsContext(
    const std::string& cert_path, const std::string& key_path) {
  namespace ssl = boost::asio::ssl;
  auto ctx = std::make_shared<ssl::context>(ssl::context::tls_server);
  ctx->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                   ssl::context::no_sslv3 | ssl::context::no_tlsv1 |
                   ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
  if (SSL_CTX_set_cipher_list(ctx->native_handle(), kTls12Ciphers) != 1 ||
      SSL_CTX_set1_groups_list(ctx->native_handle(), kGroups) != 1) {
    return MakeError("tls", "cipher profile: " + OpenSslError());
  }
  boost::system::error_code ec;
  ctx->use_certificate_chain_file(cert_path, ec);
  if (ec) {
    return MakeError(
        "tls", "cannot load certificate " + cert_path + ": " + ec.message());
  }
  ctx->use_private_key_file(key_path, ssl::context::pem, ec);
  if (ec) {
    return MakeError(
        "tls", "cannot load private key " + key_path + ": " + ec.message());
  }
  if (SSL_CTX_check_private_key(ctx->native_handle()) != 1) {
    return MakeError("tls", "the key " + key_path +
                                " does not belong to the certificate " +
                                cert_path);
  }
  return ctx;
}

Status CreateSelfSignedCertificate(const std::string& cert_path,
                                   const std::string& key_path,
                                   const std::vector<std::string>& hosts,
                                   int valid_days) {
  if (std::filesystem::exists(cert_path) || std::filesystem::exists(key_path))
    return MakeError("exists",
                     "will not overwrite " + cert_path + " or " + key_path);
  std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> key(EVP_EC_gen("P-256"),
                                                          EVP_PKEY_free);
  if (!key) return MakeError("tls", "key generation: " + OpenSslError());
  std::unique_ptr<X509, decltype(&X509_free)> cert(X509_new(), X509_free);
  if (!cert) return MakeError("tls", OpenSslError());
  X509_set_version(cert.get(), 2);  // v3, for the extensions.
  unsigned char serial[16];
  if (RAND_bytes(serial, sizeof(serial)) != 1)
    return MakeError("tls", "no randomness: " + OpenSslError());
  serial[0] &= 0x7f;  // Positive.
  std::unique_ptr<BIGNUM, decltype(&BN_free)> bn(
      BN_bin2bn(serial, sizeof(serial), nullptr), BN_free);
  BN_to_ASN1_INTEGER(bn.get(), X509_get_serialNumber(cert.get()));
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600);  // Clock skew.
  X509_gmtime_adj(X509_getm_notAfter(cert.get()),
                  static_cast<long>(valid_days) * 24 * 3600);
  X509_set_pubkey(cert.get(), key.get());
  X509_NAME* name = X509_get_subject_name(cert.get());
  const std::string cn = hosts.empty() ? "canary-station" : hosts.front();
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>("Canary"),
                             -1, -1, 0);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                             reinterpret_cast<const unsigned char*>(cn.c_str()),
                             -1, -1, 0);
  X509_set_issuer_name(cert.get(), name);
  std::string san;
  for (const auto& h : hosts) {
    boost::system::error_code ec;
    boost::asio::ip::make_address(h, ec);
    if (!san.empty()) san.push_back(',');
    san.append(ec ? "DNS:" : "IP:").append(h);
  }
  X509V3_CTX v3;
  X509V3_set_ctx_nodb(&v3);
  X509V3_set_ctx(&v3, cert.get(), cert.get(), nullptr, nullptr, 0);
  const std::pair<int, std::string> extensions[] = {
      {NID_basic_constraints, "critical,CA:FALSE"},
      {NID_key_usage, "critical,digitalSignature"},
      {NID_ext_key_usage, "serverAuth"},
      {NID_subject_alt_name, san.empty() ? "DNS:localhost" : san},
  };
  for (const auto& [nid, value] : extensions) {
    X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &v3, nid, value.c_str());
    if (ext == nullptr)
      return MakeError("tls", "certificate extension: " + OpenSslError());
    X509_add_ext(cert.get(), ext, -1);
    X509_EXTENSION_free(ext);
  }
  if (X509_sign(cert.get(), key.get(), EVP_sha256()) == 0)
    return MakeError("tls", "signing: " + OpenSslError());

  for (const auto& path : {cert_path, key_path}) {
    const auto parent = std::filesystem::path(path).parent_path();
    std::error_code fs_ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, fs_ec);
  }
  {
    // The key is created 0600 before anything is written to it.
    const mode_t old_mask = umask(077);
    File out(std::fopen(key_path.c_str(), "wx"));
    umask(old_mask);
    if (!out) return MakeError("io_error", "cannot create " + key_path);
    if (PEM_write_PrivateKey(out.get(), key.get(), nullptr, nullptr, 0, nullptr,
                             nullptr) != 1)
      return MakeError("io_error", "cannot write " + key_path);
  }
  File out(std::fopen(cert_path.c_str(), "wx"));
  if (!out) return MakeError("io_error", "cannot create " + cert_path);
  if (PEM_write_X509(out.get(), cert.get()) != 1)
    return MakeError("io_error", "cannot write " + cert_path);
  return OkStatus();
}

Result<std::string> CertificateFingerprint(const std::string& cert_path) {
  File in(std::fopen(cert_path.c_str(), "r"));
  if (!in) return MakeError("io_error", "cannot read " + cert_path);
  std::unique_ptr<X509, decltype(&X509_free)> cert(
      PEM_read_X509(in.get(), nullptr, nullptr, nullptr), X509_free);
  if (!cert) return MakeError("tls", cert_path + ": " + OpenSslError());
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (X509_digest(cert.get(), EVP_sha256(), md, &n) != 1)
    return MakeError("tls", OpenSslError());
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    if (i) out += ':';
    out += kHex[md[i] >> 4];
    out += kHex[md[i] & 15];
  }
  return out;
}

}  // namespace canary::server
