#include "server/net/http_message.h"

#include <nlohmann/json.hpp>

namespace canary::server {

namespace beast = boost::beast;
namespace http = beast::http;

beast::string_view MimeType(std::string_view path) {
  const auto dot = path.rfind('.');
  const std::string_view ext =
      dot == std::string_view::npos ? "" : path.substr(dot);
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".woff2") return "font/woff2";
  return "application/octet-stream";
}

bool IsSafeTarget(std::string_view target) {
  return !target.empty() && target[0] == '/' &&
         target.find("..") == std::string_view::npos &&
         target.find('\\') == std::string_view::npos &&
         target.find('\0') == std::string_view::npos;
}

namespace {

// An uncached response of the API with this body.
HttpResponse BodyResponse(http::status status, std::string_view content_type,
                          std::string body, unsigned version, bool keep_alive) {
  HttpResponse res{status, version};
  res.set(http::field::server, "canary-station");
  res.set(http::field::content_type,
          boost::beast::string_view(content_type.data(), content_type.size()));
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(keep_alive);
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

}  // namespace

HttpResponse JsonResponse(http::status status, std::string body,
                          unsigned version, bool keep_alive) {
  return BodyResponse(status, "application/json; charset=utf-8",
                      std::move(body), version, keep_alive);
}

HttpResponse DownloadResponse(std::string_view content_type, std::string body,
                              std::string_view filename, unsigned version,
                              bool keep_alive) {
  HttpResponse res = BodyResponse(http::status::ok, content_type,
                                  std::move(body), version, keep_alive);
  res.set(http::field::content_disposition,
          "attachment; filename=\"" + std::string(filename) + "\"");
  return res;
}

HttpResponse SpoolFileResponse(std::string_view content_type,
                               const std::string& path,
                               std::string_view filename, unsigned version,
                               bool keep_alive) {
  HttpResponse res =
      DownloadResponse(content_type, "", filename, version, keep_alive);
  res.set(beast::string_view(kSpoolFileField.data(), kSpoolFileField.size()),
          path);
  return res;
}

HttpResponse ErrorResponse(http::status status, const std::string& code,
                           const std::string& message, unsigned version,
                           bool keep_alive) {
  nlohmann::json j = {{"error", code}, {"message", message}};
  return JsonResponse(
      status, j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
      version, keep_alive);
}

HttpResponse ReadErrorResponse(beast::error_code ec) {
  if (ec == http::error::header_limit) {
    return ErrorResponse(http::status::request_header_fields_too_large,
                         "header_too_large", ec.message(), 11, false);
  }
  if (ec == http::error::body_limit || ec == http::error::buffer_overflow) {
    return ErrorResponse(http::status::payload_too_large, "too_large",
                         ec.message(), 11, false);
  }
  return ErrorResponse(http::status::bad_request, "bad_request", ec.message(),
                       11, false);
}

beast::error_code ParseRequestBounded(
    http::request_parser<http::string_body>& parser, beast::flat_buffer& buffer,
    std::size_t max_header_bytes, std::size_t& header_bytes) {
  while (!parser.is_header_done()) {
    beast::error_code ec;
    const std::size_t used =
        buffer.size() == 0 ? 0 : parser.put(buffer.data(), ec);
    buffer.consume(used);
    header_bytes += used;
    if (header_bytes > max_header_bytes) return http::error::header_limit;
    if (ec && ec != http::error::need_more) return ec;
    if (parser.is_header_done()) break;
    if (ec || used == 0) {  // Needs more than the buffer holds.
      if (header_bytes + buffer.size() > max_header_bytes)
        return http::error::header_limit;
      return http::error::need_more;
    }
  }
  // Beast 1.74 asserts (debug builds abort; boostorg/beast#2861, fixed in
  // 1.86) when it is handed a last chunk that came as "0\r\n" again with one
  // more byte. What is left of a chunked body is never under five bytes
  // ("0\r\n\r\n"), so a short buffer that starts with a '0' waits for five.
  const auto starts_short_last_chunk = [&buffer] {
    return buffer.size() < 5 &&
           static_cast<const char*>(buffer.data().data())[0] == '0';
  };
  while (!parser.is_done()) {
    if (buffer.size() == 0 || (parser.chunked() && starts_short_last_chunk()))
      return http::error::need_more;
    beast::error_code ec;
    const std::size_t used = parser.put(buffer.data(), ec);
    buffer.consume(used);
    if (ec && ec != http::error::need_more) return ec;
    if (parser.is_done()) break;
    if (ec || used == 0) return http::error::need_more;
  }
  return {};
}

}  // namespace canary::server
