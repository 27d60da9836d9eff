// Fuzzes what the station does with the bytes of one HTTP connection before
// any application code runs: Beast's request_parser with the station's
// HttpLimits, fed the way HttpSession does it (ParseRequestBounded over one
// flat_buffer kept across the requests of a keep-alive connection, a fresh
// parser for each), then the static-file path of HttpSession::OnRead and
// ServeFile: the /api/ and upgrade routing, the method check, the query cut,
// IsSafeTarget, MimeType, and the error responses (ErrorResponse, whose
// message carries the raw target).
//
// The input is the byte stream of one connection. It is read twice: in one
// piece, and in small pieces (as a slow network delivers it). Invariants: no
// crash, hang or undefined behaviour; both reads give the same requests, and
// a refusal in one is a refusal in the other (not necessarily the same one:
// once a request line arrives incomplete, Beast waits for the end of the
// header before it looks again, so "GET /x\r\n" then EOF is a "bad target"
// in one piece and a "partial message" in pieces, and garbage may run into
// the header limit, 431, instead of a syntax error, 400); a parsed request
// respects the limits, its header counted by ParseRequestBounded; a target the
// station would open stays inside the web root; every response the station
// would send serializes to HTTP that parses back to the same status and body
// (the raw target in an error message cannot split the response).
//
// Everything it calls is the station's own code (server/net/http_message.h,
// linked from canary_server), so the fuzzer checks what the station runs.
#include <boost/beast/_experimental/test/stream.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "server/net/http_message.h"
#include "tests/fuzz/fuzz_check.h"

namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using canary::fuzz::Fail;
using canary::server::HttpLimits;
using canary::server::HttpRequest;
using canary::server::HttpResponse;

constexpr std::string_view kWebRoot = "/srv/canary/web";
// A connection's requests; HttpSession has no cap, this keeps inputs fast.
constexpr int kMaxRequests = 64;

// What the station makes of one request.
struct Outcome {
  std::string what;      // "upgrade", "api ...", "file ...", "error: ...".
  int status = 0;        // The status the station answers with, 0 if none.
  bool refused = false;  // The request could not be read: answered, closed.
  bool operator==(const Outcome& o) const {
    return refused ? o.refused
                   : !o.refused && what == o.what && status == o.status;
  }
};

// A response must survive serialization: same status and body back.
template <class Body>
void CheckSerializes(const http::response<Body>& res, std::string_view input) {
  std::ostringstream out;
  out << res;
  const std::string wire = out.str();
  http::response_parser<http::string_body> parser;
  parser.eager(true);
  parser.body_limit(1 << 24);
  beast::error_code ec;
  std::size_t used = 0;
  while (!ec && !parser.is_done() && used < wire.size())
    used += parser.put(net::buffer(wire.data() + used, wire.size() - used), ec);
  if (ec || !parser.is_done() || used != wire.size())
    Fail("a response does not parse back as one HTTP response", wire, input);
  if (parser.get().result() != res.result() ||
      parser.get().body() != res.body())
    Fail("a response parses back differently", wire, input);
  if (std::distance(parser.get().begin(), parser.get().end()) !=
      std::distance(res.begin(), res.end()))
    Fail("a response parses back with other header fields", wire, input);
}

// An error response, as the station builds it; its body must be JSON with the
// message in it (invalid UTF-8 replaced, never an exception).
int Error(http::status status, const std::string& code,
          const std::string& message, std::string_view input) {
  HttpResponse res;
  try {
    res = canary::server::ErrorResponse(status, code, message, 11, false);
  } catch (const std::exception& e) {
    Fail("ErrorResponse threw", e.what(), input);
  }
  const auto json = nlohmann::json::parse(res.body(), nullptr, false);
  if (json.is_discarded() || json["error"] != code ||
      !json["message"].is_string())
    Fail("an error response is not the JSON it should be", res.body(), input);
  CheckSerializes(res, input);
  return static_cast<int>(res.result_int());
}

// HttpSession::ServeFile up to opening the file.
Outcome ServeFile(const HttpRequest& request, std::string_view input) {
  if (request.method() != http::verb::get &&
      request.method() != http::verb::head) {
    return {"method not allowed",
            Error(http::status::method_not_allowed, "method_not_allowed",
                  "only GET and HEAD", input)};
  }
  std::string target(request.target());
  if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
  if (!canary::server::IsSafeTarget(target)) {
    return {"bad path", Error(http::status::bad_request, "bad_path",
                              "illegal request target", input)};
  }
  if (target.back() == '/') target += "index.html";
  const std::string path = std::string(kWebRoot) + target;
  // The file the station would open: within the web root, whatever the
  // target. (c_str() is what it opens, so a NUL would cut the path.)
  if (path.find('\0') != std::string::npos)
    Fail("a safe path has a NUL", path, input);
  const std::string normal =
      std::filesystem::path(path).lexically_normal().string();
  if (normal.compare(0, kWebRoot.size() + 1, std::string(kWebRoot) + "/") != 0)
    Fail("a safe target leaves the web root", normal, input);
  const auto mime = canary::server::MimeType(path);
  if (mime.empty()) Fail("no MIME type", path, input);
  // Most paths are not there: the 404 carries the target.
  return {"file " + target, Error(http::status::not_found, "not_found",
                                  target + " not found", input)};
}

// HttpSession::DoRead and OnRead for every request of one connection whose
// bytes arrive 'piece' at a time (0: all at once).
std::vector<Outcome> Connection(std::string_view input, std::size_t piece) {
  const HttpLimits limits;
  static net::io_context ioc;  // Only an executor for the stream: no I/O.
  beast::test::stream stream(ioc,
                             beast::string_view(input.data(), input.size()));
  if (piece > 0) stream.read_size(piece);
  stream.close_remote();  // The end of the input is the end of the stream.
  beast::flat_buffer buffer;
  std::vector<Outcome> outcomes;
  std::size_t consumed = 0;  // Bytes of the requests read so far.
  for (int i = 0; i < kMaxRequests; ++i) {
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(limits.max_header_bytes));
    parser.body_limit(limits.max_body_bytes);
    // HttpSession::ContinueRequest and OnReadSome, synchronously.
    std::size_t header_bytes = 0;
    beast::error_code ec;
    while ((ec = canary::server::ParseRequestBounded(
                parser, buffer, limits.max_header_bytes, header_bytes)) ==
           http::error::need_more) {
      beast::error_code read_ec;
      buffer.commit(stream.read_some(buffer.prepare(4096), read_ec));
      if (read_ec == net::error::eof) {
        ec = header_bytes + buffer.size() == 0 ? http::error::end_of_stream
                                               : http::error::partial_message;
        break;
      }
      if (read_ec) Fail("the test stream failed", read_ec.message(), input);
    }
    if (ec == http::error::end_of_stream) break;  // A clean close.
    if (ec) {
      const HttpResponse refusal = canary::server::ReadErrorResponse(ec);
      CheckSerializes(refusal, input);
      outcomes.push_back({"error: " + ec.message(),
                          static_cast<int>(refusal.result_int()), true});
      break;
    }
    if (!parser.is_done()) Fail("read returned an unfinished request", input);
    HttpRequest request = parser.release();
    if (request.body().size() > limits.max_body_bytes)
      Fail("a body beyond the limit", request.body(), input);
    // Without chunks, what the parser took is the header and the body, and
    // the header is within the limit, however it arrived.
    const std::size_t took = stream.nread_bytes() - buffer.size() - consumed;
    consumed += took;
    if (header_bytes > limits.max_header_bytes)
      Fail("a header beyond the limit", input);
    if (!request.chunked() &&
        took - request.body().size() > limits.max_header_bytes)
      Fail("a header beyond the limit on the wire", input);
    if (beast::websocket::is_upgrade(request)) {
      outcomes.push_back({"upgrade", 0});
      break;  // The socket goes to the application.
    }
    const std::string_view target(request.target().data(),
                                  request.target().size());
    Outcome outcome;
    if (target.substr(0, 5) == "/api/" || target == "/api") {
      outcome = {"api " + std::string(target), 0};
    } else {
      outcome = ServeFile(request, input);
    }
    outcome.what += " " + std::string(request.method_string()) + " v" +
                    std::to_string(request.version()) + " body " +
                    std::to_string(request.body().size());
    outcomes.push_back(std::move(outcome));
    if (!request.keep_alive()) break;
  }
  return outcomes;
}

std::string Describe(const std::vector<Outcome>& outcomes) {
  std::string s;
  for (const auto& o : outcomes)
    s += std::to_string(o.status) + (o.refused ? " refused " : " ") + o.what +
         "\n";
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const auto whole = Connection(input, 0);
  // Pieces of 1 to 16 bytes, chosen by the input so that both vary.
  const std::size_t piece = 1 + (size * 7 + (size ? data[size - 1] : 0)) % 16;
  const auto pieces = Connection(input, piece);
  if (whole != pieces)
    Fail("the requests depend on how the bytes arrive", Describe(whole),
         Describe(pieces));
  return 0;
}
