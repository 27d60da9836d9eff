// Malformed and hostile HTTP against the real station, over raw TCP: bad
// request lines, path traversal, oversized headers and bodies, a slowloris
// trickle and many idle connections. Each case must get a refusal (or
// nothing, and a closed connection), never a file outside web/, and the
// station must stay up and keep serving other clients promptly. Only public
// static files are used to probe the station (/style.css): /api/ will need a
// session.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/resource.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "tests/support/station_process.h"

namespace canary {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;
using testing::StationProcess;
using Clock = std::chrono::steady_clock;

// The HTTP read deadline the trickle test gives the station
// (--http-read-timeout; 30 s by default): a request must be complete within
// it.
constexpr int kReadTimeoutS = 6;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Reply {
  int status = 0;  // 0: no complete response arrived.
  std::string body;
  bool closed = false;  // The station ended the connection (FIN or RST).
  std::string raw;      // Everything received.
  std::string end;      // How the connection ended ("eof", "reset", ...).
};

// The first HTTP response in 'raw', if complete. An answer to HEAD has a
// Content-Length but no body.
void ParseResponse(Reply* reply, bool to_head) {
  http::response_parser<http::string_body> parser;
  parser.eager(true);
  parser.skip(to_head);
  parser.body_limit(64 << 20);
  std::size_t offset = 0;
  while (!parser.is_done() && offset < reply->raw.size()) {
    beast::error_code ec;
    const std::size_t used = parser.put(
        net::buffer(reply->raw.data() + offset, reply->raw.size() - offset),
        ec);
    if (ec || used == 0) break;
    offset += used;
  }
  if (parser.is_done()) {
    reply->status = static_cast<int>(parser.get().result_int());
    reply->body = parser.get().body();
  }
}

// One raw TCP connection to the station.
class RawClient {
 public:
  // 'from' is the source address: any of 127.0.0.0/8 reaches the station on
  // 127.0.0.1, so one machine can play several clients.
  explicit RawClient(unsigned short port, const char* from = "127.0.0.1")
      : socket_(ioc_) {
    socket_.open(tcp::v4());
    socket_.bind(tcp::endpoint(net::ip::make_address(from), 0));
    socket_.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  }

  // Writes all of 'bytes'; false (and write_error()) if the station closed
  // or reset the connection first.
  bool Send(std::string_view bytes) {
    if (!sent_) head_ = bytes.substr(0, 5) == "HEAD ";
    sent_ = true;
    beast::error_code ec;
    net::write(socket_, net::buffer(bytes.data(), bytes.size()), ec);
    if (ec) write_error_ = ec.message();
    return !ec;
  }

  // Each Send leaves at once (no Nagle), so pieces arrive apart.
  void NoDelay() { socket_.set_option(tcp::no_delay(true)); }

  void ShutdownSend() {
    beast::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_send, ec);
  }

  // Reads until a whole response has arrived, the connection ends or
  // 'timeout_s' passes. With 'wait_close_s' > 0 it then waits up to that
  // long for the station to close the connection.
  Reply Read(double timeout_s, double wait_close_s = 0) {
    Reply reply;
    const auto start = Clock::now();
    std::optional<Clock::time_point> answered;
    while (true) {
      double left = timeout_s - SecondsSince(start);
      if (answered) {
        left = wait_close_s -
               std::chrono::duration<double>(Clock::now() - *answered).count();
      }
      if (left <= 0) break;
      pollfd p{socket_.native_handle(), POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left * 1000) + 1) <= 0) continue;
      char buf[16384];
      beast::error_code ec;
      const std::size_t n = socket_.read_some(net::buffer(buf), ec);
      reply.raw.append(buf, n);
      if (ec) {
        reply.closed = true;
        reply.end = ec == net::error::eof ? "eof" : ec.message();
        break;
      }
      if (!answered) {
        ParseResponse(&reply, head_);
        if (reply.status != 0) {
          if (wait_close_s <= 0) return reply;
          answered = Clock::now();
        }
      }
    }
    if (reply.status == 0) ParseResponse(&reply, head_);
    return reply;
  }

  // Whether the station has closed the connection (without waiting).
  bool PeerClosed() {
    pollfd p{socket_.native_handle(), POLLIN, 0};
    if (::poll(&p, 1, 0) <= 0) return false;
    char c;
    beast::error_code ec;
    socket_.read_some(net::buffer(&c, 1), ec);
    return static_cast<bool>(ec);
  }

  const std::string& write_error() const { return write_error_; }

 private:
  net::io_context ioc_;
  tcp::socket socket_;
  std::string write_error_;
  bool sent_ = false;
  bool head_ = false;  // The first request sent was a HEAD.
};

// Sends 'request' on a fresh connection; the response, waiting up to
// 'wait_close_s' after it for the connection to close.
Reply Exchange(unsigned short port, std::string_view request,
               double wait_close_s = 0) {
  RawClient client(port);
  client.Send(request);
  return client.Read(5, wait_close_s);
}

std::string Get(std::string_view target, std::string_view extra_headers = "") {
  return "GET " + std::string(target) + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
         std::string(extra_headers) + "\r\n";
}

// The station process is alive and answers a static file at once.
void ExpectServing(StationProcess& station, const std::string& after) {
  SCOPED_TRACE("after " + after);
  const auto exited = station.process().Wait(0);
  ASSERT_FALSE(exited.has_value())
      << "the station exited with " << *exited << "; log:\n"
      << station.log();
  const auto start = Clock::now();
  const Reply r = Exchange(station.port(), Get("/style.css"));
  EXPECT_EQ(r.status, 200) << r.raw.substr(0, 300) << " (" << r.end << ")";
  EXPECT_FALSE(r.body.empty());
  EXPECT_LT(SecondsSince(start), 2.0) << "a healthy request was slow";
  EXPECT_EQ(station.log().find("network handler failed"), std::string::npos)
      << station.log();
}

std::string Printable(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 80)) {
    if (c >= 0x20 && c < 0x7f) {
      out += c;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02x", static_cast<unsigned char>(c));
      out += hex;
    }
  }
  return out;
}

TEST(HttpRobustnessTest, MalformedRequestLinesAreRefused) {
  StationProcess station;
  // Each gets a 400 and the connection is closed.
  std::mt19937 rng(4);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  const std::vector<std::string> bad = {
      "GET\r\n\r\n",                                  // No target.
      "GET \r\n\r\n",                                 // Empty target.
      "GET / HTTP/1.1\r\n",                           // ... then half-closed.
      "GET /index.html HTTP/2.0\r\nHost: x\r\n\r\n",  // Unsupported version.
      "GET /index.html HTTP/1.1 extra\r\nHost: x\r\n\r\n",
      "G@T / HTTP/1.1\r\nHost: x\r\n\r\n",  // Not a token.
      " GET / HTTP/1.1\r\nHost: x\r\n\r\n",
      "GET / HTTP/1.1\r\nNo colon here\r\n\r\n",  // Bad header line.
      "GET / HTTP/1.1\r\nBad Name: x\r\n\r\n",
      "GET / HTTP/1.1\r\nX: a\rb\r\n\r\n",  // Bare CR in a value.
      // A TLS ClientHello (https:// to the plain HTTP port).
      std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11) +
          std::string(64, '\x5a'),
      garbage,
      std::string("\0\0\0\0\r\n\r\n", 8),
  };
  for (const std::string& request : bad) {
    SCOPED_TRACE("request: " + Printable(request));
    RawClient client(station.port());
    client.Send(request);
    // A request cut short is only known to be bad at the end of the stream.
    if (request == "GET / HTTP/1.1\r\n") client.ShutdownSend();
    const Reply r = client.Read(5, 5);
    EXPECT_EQ(r.status, 400) << r.raw.substr(0, 300) << " (" << r.end << ")";
    EXPECT_NE(r.body.find("bad_request"), std::string::npos) << r.body;
    EXPECT_TRUE(r.closed) << "the connection was left open";
  }
  ExpectServing(station, "malformed request lines");
  {
    // Every refusal is counted where the operator looks.
    const auto health = testing::HttpGet(station.port(), "/api/health");
    ASSERT_EQ(health.status, 200);
    const auto j = nlohmann::json::parse(health.body);
    EXPECT_EQ(j.value("http_requests_refused", -1),
              static_cast<int>(bad.size()))
        << health.body;
  }

  // An unknown method parses; the static files allow GET and HEAD only.
  for (const char* method : {"FOO", "POST", "PUT", "DELETE", "OPTIONS"}) {
    SCOPED_TRACE(method);
    const Reply r = Exchange(
        station.port(),
        std::string(method) +
            " /style.css HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n");
    EXPECT_EQ(r.status, 405) << r.raw.substr(0, 300);
  }
  ExpectServing(station, "unknown methods");

  // HTTP/0.9 ("GET /path" and no version): refused at once, since what
  // follows the target is not " HTTP/".
  {
    RawClient client(station.port());
    client.Send("GET /style.css\r\n");
    const Reply r = client.Read(5, 5);
    EXPECT_EQ(r.status, 400) << r.raw.substr(0, 300) << " (" << r.end << ")";
    EXPECT_TRUE(r.closed);
  }
  ExpectServing(station, "an HTTP/0.9 request");
}

TEST(HttpRobustnessTest, PathTraversalNeverLeavesTheWebRoot) {
  StationProcess station;
  // The station takes the target literally (no percent-decoding) and refuses
  // "..", backslashes and NUL, so these are 400 or 404, and never the file.
  const std::vector<std::string> targets = {
      "/../../etc/passwd",
      "/../../../../../../../../etc/passwd",
      "/%2e%2e/%2e%2e/etc/passwd",
      "/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
      "/%252e%252e/%252e%252e/etc/passwd",
      "/..%2f..%2fetc/passwd",
      "/..%5c..%5cetc/passwd",
      "/..\\..\\etc\\passwd",
      "/\\..\\..\\etc\\passwd",
      "/vendor/../../../etc/passwd",
      "/./../etc/passwd",
      "/.../.../etc/passwd",
      "//etc/passwd",
      "/etc/passwd",
      "/%00/../../etc/passwd",
      "/index.html%00../../etc/passwd",
      "/api/../../etc/passwd",
      "/api/..%2f..%2fetc/passwd",
      "../../etc/passwd",
      "etc/passwd",
      "*",
      "http://127.0.0.1/../../etc/passwd",
      "file:///etc/passwd",
      "/../../etc/passwd?x=1",
      "/../../etc/passwd#x",
  };
  for (const std::string& target : targets) {
    for (const char* method : {"GET", "HEAD"}) {
      SCOPED_TRACE(std::string(method) + " " + target);
      const Reply r =
          Exchange(station.port(), std::string(method) + " " + target +
                                       " HTTP/1.1\r\nHost: "
                                       "127.0.0.1\r\n\r\n");
      if (std::string_view(method) == "GET") {
        EXPECT_GE(r.status, 400) << r.raw.substr(0, 300);
        EXPECT_LT(r.status, 500) << r.raw.substr(0, 300);
      }
      EXPECT_EQ(r.raw.find("root:"), std::string::npos) << r.raw;
    }
  }
  // A NUL or a raw control character in the target is refused by the parser.
  for (const std::string& request :
       {std::string("GET /etc/passwd\0.css HTTP/1.1\r\nHost: x\r\n\r\n", 43),
        std::string("GET /../\0/etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n", 42),
        std::string("GET /\x01../etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n")}) {
    SCOPED_TRACE(Printable(request));
    const Reply r = Exchange(station.port(), request, 5);
    EXPECT_EQ(r.status, 400) << r.raw.substr(0, 300);
    EXPECT_EQ(r.raw.find("root:"), std::string::npos) << r.raw;
    EXPECT_TRUE(r.closed);
  }
  // The query is cut off before the path is checked and opened.
  const Reply query =
      Exchange(station.port(), Get("/style.css?/../../../../etc/passwd"));
  EXPECT_EQ(query.status, 200);
  EXPECT_EQ(query.raw.find("root:"), std::string::npos);
  ExpectServing(station, "path traversal");
}

TEST(HttpRobustnessTest, OversizedHeadersAreRefusedAndTheConnectionClosed) {
  StationProcess station;
  // HttpLimits::max_header_bytes is 16 KiB for the request line and fields
  // together; the station answers 431 ("header_too_large") and closes.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"one 16 KiB header",
       Get("/style.css", "X-Big: " + std::string(16 << 10, 'a') + "\r\n")},
      {"one 1 MiB header",
       Get("/style.css", "X-Big: " + std::string(1 << 20, 'a') + "\r\n")},
      {"a 100 KiB request line",
       Get("/style.css?" + std::string(100 << 10, 'a'))},
      {"a 100 KiB path", Get("/" + std::string(100 << 10, 'a'))},
      {"a header name of 16 KiB",
       Get("/style.css", std::string(16 << 10, 'X') + ": 1\r\n")},
      {"2000 small headers", Get("/style.css",
                                 [] {
                                   std::string h;
                                   for (int i = 0; i < 2000; ++i)
                                     h += "X-Header-" + std::to_string(i) +
                                          ": v\r\n";
                                   return h;
                                 }())},
  };
  for (const auto& [name, request] : cases) {
    SCOPED_TRACE(name);
    RawClient client(station.port());
    // The station may stop reading (and close) before the client has written
    // everything; the write then fails, but the answer is still readable.
    client.Send(request);
    const Reply r = client.Read(5, 5);
    EXPECT_EQ(r.status, 431) << r.raw.substr(0, 300) << " (" << r.end
                             << ", write: " << client.write_error() << ")";
    EXPECT_TRUE(r.closed) << "the connection was left open";
    ExpectServing(station, name);
  }

  // Many headers within the limit are fine.
  std::string headers;
  for (int i = 0; i < 200; ++i) headers += "X-" + std::to_string(i) + ": v\r\n";
  ASSERT_LT(headers.size(), 8u << 10);
  const Reply r = Exchange(station.port(), Get("/style.css", headers));
  EXPECT_EQ(r.status, 200) << r.raw.substr(0, 300);
  // A big cookie jar (other services on the same host share it) still fits,
  // and the limit is exact: the header one byte over is refused.
  const std::string base = Get("/style.css", "Cookie: ");
  const std::size_t room = (16u << 10) - base.size() - 2;  // 2: its CRLF.
  const Reply fits =
      Exchange(station.port(),
               Get("/style.css", "Cookie: " + std::string(room, 'c') + "\r\n"));
  EXPECT_EQ(fits.status, 200) << fits.raw.substr(0, 300);
  const Reply over = Exchange(
      station.port(),
      Get("/style.css", "Cookie: " + std::string(room + 1, 'c') + "\r\n"));
  EXPECT_EQ(over.status, 431) << over.raw.substr(0, 300);
  ExpectServing(station, "200 headers");
}

// Beast 1.74's request_parser bounds only the unparsed rest of its buffer by
// header_limit: fields it has parsed are consumed and forgotten, so a stream
// of short complete fields ("X:\r\n") would grow one request's header
// without bound. The station counts the header itself (ParseHeaderBounded).
TEST(HttpRobustnessTest, ManyEmptyHeadersAreBoundedByTheHeaderLimit) {
  StationProcess station;
  std::string headers;
  for (int i = 0; i < 10000; ++i) headers += "X:\r\n";
  RawClient client(station.port());
  client.Send(Get("/style.css", headers));
  const Reply r = client.Read(5, 5);
  EXPECT_EQ(r.status, 431) << r.raw.substr(0, 300) << " (" << r.end << ")";
  EXPECT_TRUE(r.closed);
  ExpectServing(station, "40 KB of empty headers");
}

// Error answers to HEAD (404, 400) must not carry their JSON body (RFC 9110,
// 9.3.2): a keep-alive client would read it as the start of the next
// response.
TEST(HttpRobustnessTest, AnErrorAnswerToHeadHasNoBody) {
  StationProcess station;
  RawClient client(station.port());
  // Without a session that is a 401 with a JSON body (on GET).
  client.Send("HEAD /no-such-file.css HTTP/1.1\r\nHost: x\r\n\r\n" +
              Get("/style.css", "Connection: close\r\n"));
  const Reply r = client.Read(5, 5);
  const auto end_of_head = r.raw.find("\r\n\r\n");
  ASSERT_NE(end_of_head, std::string::npos) << r.raw;
  EXPECT_EQ(r.raw.find("HTTP/1.1 401"), 0u) << r.raw;
  EXPECT_EQ(r.raw.substr(end_of_head + 4, 12), "HTTP/1.1 200") << r.raw;
}

TEST(HttpRobustnessTest, HugeOrBrokenBodyLengthsAreRefused) {
  StationProcess station;
  const std::vector<std::tuple<std::string, std::string, int>> cases = {
      // Over HttpLimits::max_body_bytes (64 KiB), announced and never sent:
      // refused on the header alone.
      {"Content-Length 100 GB",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nContent-Length: "
       "100000000000\r\n\r\n",
       413},
      {"Content-Length 100 GB on /api/",
       "POST /api/robots/ugv1/commands HTTP/1.1\r\nHost: x\r\n"
       "Content-Type: application/json\r\nContent-Length: "
       "100000000000\r\n\r\n",
       413},
      {"Content-Length 65537",
       "PUT /index.html HTTP/1.1\r\nHost: x\r\nContent-Length: 65537\r\n\r\n",
       413},
      {"Content-Length beyond 2^64",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nContent-Length: "
       "99999999999999999999999\r\n\r\n",
       400},
      {"negative Content-Length",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n",
       400},
      {"two different Content-Lengths",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nContent-Length: 1\r\n"
       "Content-Length: 2\r\n\r\nab",
       400},
      {"a huge chunk",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: "
       "chunked\r\n\r\nffffffffffff\r\n",
       413},
      {"a chunk size beyond 2^64",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: "
       "chunked\r\n\r\nfffffffffffffffffffff\r\n",
       400},
      {"a bad chunk size",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: "
       "chunked\r\n\r\nzz\r\n",
       400},
      {"chunks past the body limit",
       "POST /style.css HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: "
       "chunked\r\n\r\n" +
           [] {
             std::string body;
             for (int i = 0; i < 20; ++i)
               body += "1000\r\n" + std::string(0x1000, 'b') + "\r\n";
             return body;
           }(),
       413},
  };
  for (const auto& [name, request, expected] : cases) {
    SCOPED_TRACE(name);
    RawClient client(station.port());
    client.Send(request);
    const Reply r = client.Read(5, 5);
    EXPECT_EQ(r.status, expected) << r.raw.substr(0, 300) << " (" << r.end
                                  << ", write: " << client.write_error() << ")";
    EXPECT_TRUE(r.closed) << "the connection was left open";
    ExpectServing(station, name);
  }
}

TEST(HttpRobustnessTest, AChunkedBodyIsReadInWhateverPiecesItArrives) {
  StationProcess station;
  // Beast 1.74 asserts (and a debug build aborts) when the last chunk comes
  // as "0\r\n", then "\r", then "\n" (boostorg/beast#2861). Every delivery
  // must give the same answer, with the connection kept for the next request.
  const std::vector<std::vector<std::string>> deliveries = {
      {"0\r\n", "\r", "\n"},
      {"0\r\n\r", "\n"},
      {"0", "\r", "\n", "\r", "\n"},
      {"3\r\nabc\r\n", "0\r\n", "\r", "\n"},
      {"3\r\nab", "c\r", "\n0", "\r\n", "\r\n"},
      {"1\r\na\r\n0\r\nX-Trailer: 1\r", "\n", "\r", "\n"},
  };
  for (const auto& pieces : deliveries) {
    std::string name;
    for (const auto& p : pieces) name += "[" + Printable(p) + "]";
    SCOPED_TRACE(name);
    RawClient client(station.port());
    client.NoDelay();
    ASSERT_TRUE(
        client.Send("POST /style.css HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: "
                    "chunked\r\n\r\n"));
    for (const auto& piece : pieces) {
      std::this_thread::sleep_for(std::chrono::milliseconds(40));
      ASSERT_TRUE(client.Send(piece)) << client.write_error();
    }
    const Reply r = client.Read(5);
    // A static file takes only GET and HEAD: 405, once the body is read.
    EXPECT_EQ(r.status, 405) << r.raw.substr(0, 300) << " (" << r.end << ")";
    EXPECT_FALSE(r.closed) << r.end;
    ASSERT_TRUE(client.Send(Get("/style.css"))) << client.write_error();
    const Reply next = client.Read(5);
    EXPECT_EQ(next.status, 200) << next.raw.substr(0, 300);
  }
  ExpectServing(station, "chunked bodies in pieces");
}

TEST(HttpRobustnessTest, ASlowlorisTrickleIsCutOffAndOthersAreServed) {
  StationProcess station(
      {"--http-read-timeout", std::to_string(kReadTimeoutS)});
  // Three connections each send a header one byte every 200 ms, never
  // finishing it. The station's read deadline covers the whole request, so
  // it closes them kReadTimeoutS after they started; meanwhile everyone
  // else is served at once.
  constexpr int kConnections = 3;
  std::vector<std::unique_ptr<RawClient>> slow;
  for (int i = 0; i < kConnections; ++i) {
    slow.push_back(std::make_unique<RawClient>(station.port()));
    ASSERT_TRUE(slow.back()->Send("GET /style.css HTTP/1.1\r\nX-Slow: "));
  }
  const auto start = Clock::now();
  std::vector<std::optional<double>> closed_after(kConnections);
  double slowest_probe_s = 0;
  int probes = 0;
  auto next_probe = start;
  while (SecondsSince(start) < kReadTimeoutS + 15) {
    bool all_closed = true;
    for (int i = 0; i < kConnections; ++i) {
      if (closed_after[i]) continue;
      if (slow[i]->PeerClosed() || !slow[i]->Send("a")) {
        closed_after[i] = SecondsSince(start);
      } else {
        all_closed = false;
      }
    }
    if (all_closed) break;
    if (Clock::now() >= next_probe) {
      const auto t = Clock::now();
      const Reply r = Exchange(station.port(), Get("/style.css"));
      EXPECT_EQ(r.status, 200) << "at " << SecondsSince(start) << " s";
      slowest_probe_s = std::max(slowest_probe_s, SecondsSince(t));
      ++probes;
      next_probe = t + std::chrono::milliseconds(500);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (int i = 0; i < kConnections; ++i) {
    SCOPED_TRACE("slow connection " + std::to_string(i));
    ASSERT_TRUE(closed_after[i].has_value())
        << "still open after " << SecondsSince(start) << " s";
    EXPECT_GT(*closed_after[i], kReadTimeoutS - 2);
    EXPECT_LT(*closed_after[i], kReadTimeoutS + 5);
  }
  EXPECT_GE(probes, 10);
  EXPECT_LT(slowest_probe_s, 1.0);
  ExpectServing(station, "the trickle");
}

// Connections per address are capped (--max-connections-per-address, 128 by
// default): past it one address is refused with a 503 and a close, while
// other addresses, and the capped one once it lets go, are served.
TEST(HttpRobustnessTest, ConnectionsPerAddressAreCappedAndOthersServed) {
  StationProcess station;
  constexpr int kLimit = 128;
  std::vector<std::unique_ptr<RawClient>> idle;
  for (int i = 0; i < kLimit; ++i)
    idle.push_back(std::make_unique<RawClient>(station.port(), "127.0.0.2"));
  ExpectServing(station, "opening 128 idle connections");
  // Each of them is a real connection that can still make a request.
  for (int i = 0; i < kLimit; i += 16) {
    SCOPED_TRACE("idle connection " + std::to_string(i));
    ASSERT_TRUE(idle[i]->Send(Get("/style.css")));
    const Reply r = idle[i]->Read(5);
    EXPECT_EQ(r.status, 200) << r.raw.substr(0, 300);
  }
  // One more from the same address: refused, whether or not it has spoken.
  for (int i = 0; i < 5; ++i) {
    SCOPED_TRACE("connection " + std::to_string(kLimit + i));
    RawClient extra(station.port(), "127.0.0.2");
    extra.Send(Get("/style.css"));
    const Reply r = extra.Read(5, 5);
    EXPECT_TRUE(r.closed);
    // The 503 arrives unless the close overtook it (a reset).
    if (r.status != 0) {
      EXPECT_EQ(r.status, 503) << r.raw.substr(0, 300);
    } else {
      EXPECT_EQ(r.end, "Connection reset by peer") << r.raw;
    }
  }
  // Other addresses are not affected: 72 more idle ones, 200 in all.
  std::vector<std::unique_ptr<RawClient>> others;
  for (int i = 0; i < 72; ++i)
    others.push_back(std::make_unique<RawClient>(station.port(), "127.0.0.3"));
  ExpectServing(station, "200 idle connections from two addresses");
  {
    const auto health = testing::HttpGet(station.port(), "/api/health");
    ASSERT_EQ(health.status, 200);
    const auto j = nlohmann::json::parse(health.body);
    EXPECT_GE(j.value("http_connections_refused", 0), 5) << health.body;
    EXPECT_GE(j.value("http_connections", 0), 200) << health.body;
  }
  // Half of them start a request and drop it; the rest just go away. Then
  // the capped address gets in again.
  for (int i = 0; i < kLimit; i += 2) idle[i]->Send("GET /sty");
  idle.clear();
  others.clear();
  std::optional<Reply> again;
  for (int attempt = 0; attempt < 50 && (!again || again->status != 200);
       ++attempt) {
    if (attempt > 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    RawClient client(station.port(), "127.0.0.2");
    client.Send(Get("/style.css"));
    again = client.Read(5);
  }
  EXPECT_EQ(again->status, 200) << again->raw.substr(0, 300);
  ExpectServing(station, "dropping 200 connections");
}

// Issue 26, defect 10: with a low descriptor limit, 120 half-open
// connections left none for anybody else and /api/health timed out. The
// station now caps its connections at half its limit and keeps a share for
// addresses that hold few.
TEST(HttpRobustnessTest, ALowDescriptorLimitStillLeavesRoomForTheOperator) {
  rlimit saved{};
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &saved), 0);
  rlimit low = saved;
  low.rlim_cur = 200;  // The station inherits it; at most 100 connections.
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &low), 0);
  std::unique_ptr<StationProcess> station;
  try {
    station = std::make_unique<StationProcess>();
  } catch (...) {
    setrlimit(RLIMIT_NOFILE, &saved);
    throw;
  }
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &saved), 0);
  std::vector<std::unique_ptr<RawClient>> half_open;
  for (int i = 0; i < 240; ++i) {
    half_open.push_back(std::make_unique<RawClient>(
        station->port(), i % 2 == 0 ? "127.0.0.2" : "127.0.0.3"));
    half_open.back()->Send("GET /sty");
  }
  ExpectServing(*station, "240 half-open connections from two addresses");
  const auto health = testing::HttpGet(station->port(), "/api/health");
  ASSERT_EQ(health.status, 200);
  const auto j = nlohmann::json::parse(health.body);
  EXPECT_EQ(j.value("http_connections_max", 0), 100) << health.body;
  EXPECT_LE(j.value("http_connections", 0), 100) << health.body;
  EXPECT_GE(j.value("http_connections_refused", 0), 140) << health.body;
  EXPECT_EQ(station->log().find("accept failed"), std::string::npos)
      << station->log();
}

TEST(HttpRobustnessTest, PipelinedRequestsAndGarbageAfterThem) {
  StationProcess station;
  // Two good requests, then garbage on the same connection: two answers,
  // then a 400 and the end of the connection.
  RawClient client(station.port());
  client.Send(Get("/style.css") + Get("/login.html") + "\x01\x02\x03\r\n\r\n");
  const Reply r = client.Read(5, 5);
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.raw.find("HTTP/1.1 200"), 0u) << r.raw.substr(0, 300);
  const auto second = r.raw.find("HTTP/1.1 200", 1);
  EXPECT_NE(second, std::string::npos);
  EXPECT_NE(r.raw.find("HTTP/1.1 400", second), std::string::npos)
      << r.raw.substr(r.raw.size() > 400 ? r.raw.size() - 400 : 0);
  ExpectServing(station, "pipelined requests");
}

}  // namespace
}  // namespace canary
