// TLS for the station's port: a server context from PEM files, and a
// self-signed certificate for sites without a certificate authority.
#ifndef CANARY_SERVER_NET_TLS_H_
#define CANARY_SERVER_NET_TLS_H_

#include <boost/asio/ssl/context.hpp>
#include <memory>
#include <string>
#include <vector>

#include "common/result.h"

namespace canary::server {

// TLS 1.2 and 1.3 only, Mozilla's "intermediate" profile (TLS 1.2: ECDHE
// key exchange with AES-GCM or ChaCha20-Poly1305 only; groups X25519, P-256,
// P-384), with the certificate chain and key from PEM files. Errors name the
// file and OpenSSL's reason.
Result<std::shared_ptr<boost::asio::ssl::context>> MakeTlsContext(
    const std::string& cert_path, const std::string& key_path);

// Writes a new self-signed certificate (ECDSA P-256, SHA-256, valid
// 'valid_days') for 'hosts' (DNS names or IP addresses, as subject
// alternative names) to cert_path, and its key to key_path (mode 0600).
// Refuses to overwrite either file.
Status CreateSelfSignedCertificate(const std::string& cert_path,
                                   const std::string& key_path,
                                   const std::vector<std::string>& hosts,
                                   int valid_days = 825);

// The certificate's SHA-256 fingerprint ("AB:CD:..."), for operators to
// compare with what their browser shows.
Result<std::string> CertificateFingerprint(const std::string& cert_path);

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_TLS_H_
