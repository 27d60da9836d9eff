// HTTP messages without a connection: the station's request limits, the
// bounded header parse, the responses every session sends (JSON, errors,
// security headers) and the static-file rules (which targets may be opened,
// which MIME type a file gets). Apart from the session so that the fuzz
// target and tests use exactly these functions.
#ifndef CANARY_SERVER_NET_HTTP_MESSAGE_H_
#define CANARY_SERVER_NET_HTTP_MESSAGE_H_

#include <atomic>
#include <boost/beast/core/error.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/core/string.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/parser.hpp>
#include <boost/beast/http/string_body.hpp>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace canary::server {

using HttpRequest =
    boost::beast::http::request<boost::beast::http::string_body>;
using HttpResponse =
    boost::beast::http::response<boost::beast::http::string_body>;

struct HttpLimits {
  // Request line and fields together, CRLFs included. Browsers send every
  // cookie of the host, and cookies ignore ports: other services on the same
  // machine add theirs, so this is larger than a bare request needs.
  std::size_t max_header_bytes = 16 * 1024;
  std::size_t max_body_bytes = 64 * 1024;
  int read_timeout_s = 30;
};

// What the HTTP sessions refused, for /api/health: each is a client the
// station did not serve, and a rising count is an operator's first hint of a
// scanner, a misconfigured robot (plain HTTP to a TLS port) or an attack.
struct HttpCounters {
  // TLS handshakes that failed: plain HTTP to the TLS port, an untrusted
  // client, a scanner, a handshake over its 10 s deadline.
  std::atomic<uint64_t> tls_handshakes_failed{0};
  // Requests answered 400, 413 or 431 and closed: malformed, oversized.
  std::atomic<uint64_t> requests_refused{0};
  // Requests not complete within the read timeout (slow or stalled peers).
  std::atomic<uint64_t> read_timeouts{0};
};

// Parses the request in 'buffer' into 'parser' (a fresh parser, or one this
// returned need_more for), consuming what it parsed; 'header_bytes' counts
// the header so far. Beast 1.74 bounds only the unparsed rest of the buffer
// by header_limit, so a stream of tiny complete fields ("X:\r\n") would never
// be refused; this counts every byte of the header. The body is bounded by
// the parser's body_limit. Returns http::error::need_more (read more into
// 'buffer' and call again), http::error::header_limit once the header passes
// 'max_header_bytes', another parse error, or success: the request is done.
// Cost: linear in the bytes.
boost::beast::error_code ParseRequestBounded(
    boost::beast::http::request_parser<boost::beast::http::string_body>& parser,
    boost::beast::flat_buffer& buffer, std::size_t max_header_bytes,
    std::size_t& header_bytes);

// A download whose body is the file at 'path' (a spool the application
// wrote, too large to hold in memory): the session opens the file, removes
// its name, streams it and closes it. The path travels in the internal
// field kSpoolFileField, which the session strips; it never reaches the
// client. An empty file is an empty body.
inline constexpr std::string_view kSpoolFileField = "X-Canary-Spool-File";
HttpResponse SpoolFileResponse(std::string_view content_type,
                               const std::string& path,
                               std::string_view filename, unsigned version,
                               bool keep_alive);

// Builds a JSON response ("application/json; charset=utf-8", no caching).
HttpResponse JsonResponse(boost::beast::http::status status, std::string body,
                          unsigned version, bool keep_alive);
// A file to save ("Content-Disposition: attachment"), not cached.
HttpResponse DownloadResponse(std::string_view content_type, std::string body,
                              std::string_view filename, unsigned version,
                              bool keep_alive);
// Headers every response carries: no sniffing, no framing, no referrer, and
// a content security policy that allows only this station's own files.
// Under TLS ('tls'), HSTS too: browsers then refuse plain HTTP to this host
// for two years (Mozilla's value); not includeSubDomains, since the
// station's name may share a domain with hosts it does not speak for.
template <class Response>
void SetSecurityHeaders(Response& response, bool tls) {
  if (tls) response.set("Strict-Transport-Security", "max-age=63072000");
  response.set("X-Content-Type-Options", "nosniff");
  response.set("X-Frame-Options", "DENY");
  response.set("Referrer-Policy", "no-referrer");
  response.set("Content-Security-Policy",
               "default-src 'self'; img-src 'self' data: blob:; style-src "
               "'self' 'unsafe-inline'; connect-src 'self'; "
               "frame-ancestors 'none'; base-uri 'none'; form-action 'self'");
}

// {"error": code, "message": message} with the given status.
HttpResponse ErrorResponse(boost::beast::http::status status,
                           const std::string& code, const std::string& message,
                           unsigned version, bool keep_alive);

// The answer to a request that could not be read ('ec' from the parser):
// 431 for an oversized header, 413 for an oversized body, else 400. Always
// "Connection: close": the rest of the stream cannot be trusted.
HttpResponse ReadErrorResponse(boost::beast::error_code ec);

// The Content-Type for a file of the dashboard, from its extension
// ("application/octet-stream" for unknown ones).
boost::beast::string_view MimeType(std::string_view path);

// True if 'target' (the request target without its query) may be opened
// under the web root: absolute, no "..", no backslash, no NUL.
bool IsSafeTarget(std::string_view target);

}  // namespace canary::server

#endif  // CANARY_SERVER_NET_HTTP_MESSAGE_H_
