#include "server/api/export_job.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace canary::server {
namespace {

namespace http = boost::beast::http;

// A source of 'pages' pages of two rows each, counting its turns.
struct Pages {
  int pages = 3;
  int written = 0;
  // Each test its own, as ctest runs them side by side.
  std::string prefix = "canary-export-test";
  std::optional<int> fail_at, throw_at, break_disk_at;
  std::optional<bool> done_ok;
  int64_t done_rows = -1;

  ExportSource Source() {
    ExportSource s;
    s.what = "test export";
    s.spool_prefix = prefix;
    s.content_type = "text/csv";
    s.filename = "rows.csv";
    s.begin = [](std::ostream& out) { out << "id\n"; };
    s.end = [](std::ostream& out) { out << "end\n"; };
    s.next_page = [this](std::ostream& out) -> Result<ExportPage> {
      const int page = ++written;
      if (fail_at == page) return MakeError("storage_error", "database gone");
      if (throw_at == page) throw std::runtime_error("bug");
      if (break_disk_at == page) out.setstate(std::ios::badbit);
      out << page << "a\n" << page << "b\n";
      return ExportPage{2, page < pages};
    };
    s.done = [this](bool ok, int64_t rows) {
      done_ok = ok;
      done_rows = rows;
    };
    return s;
  }
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ExportJobTest, EachPageIsATurnOfItsOwnThenTheFileIsTheAnswer) {
  boost::asio::io_context turns;
  Pages pages;
  std::optional<HttpResponse> answer;
  StartExport(turns, pages.Source(), 11, true,
              [&](HttpResponse r) { answer = std::move(r); });
  // The first page at once, the others one per turn: robots get theirs
  // between them.
  EXPECT_EQ(pages.written, 1);
  EXPECT_FALSE(answer.has_value());
  EXPECT_EQ(turns.poll_one(), 1u);
  EXPECT_EQ(pages.written, 2);
  turns.poll();
  EXPECT_EQ(pages.written, 3);
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(answer->result(), http::status::ok);
  EXPECT_TRUE(answer->keep_alive());
  const std::string path(answer->at(boost::beast::string_view(
      kSpoolFileField.data(), kSpoolFileField.size())));
  EXPECT_EQ(Slurp(path), "id\n1a\n1b\n2a\n2b\n3a\n3b\nend\n");
  EXPECT_NE(std::string(answer->at(http::field::content_disposition))
                .find("rows.csv"),
            std::string::npos);
  EXPECT_EQ(pages.done_ok, true);
  EXPECT_EQ(pages.done_rows, 6);
  std::filesystem::remove(path);  // The session's to remove once sent.
}

TEST(ExportJobTest, AFailingSourceIs503AndLeavesNoFile) {
  boost::asio::io_context turns;
  Pages pages;
  pages.fail_at = 2;
  pages.prefix = "canary-export-test-failing";
  std::optional<HttpResponse> answer;
  StartExport(turns, pages.Source(), 11, false,
              [&](HttpResponse r) { answer = std::move(r); });
  turns.poll();
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(answer->result(), http::status::service_unavailable);
  EXPECT_NE(answer->body().find("export_failed"), std::string::npos);
  EXPECT_NE(answer->body().find("database gone"), std::string::npos);
  EXPECT_EQ(answer->count(boost::beast::string_view(kSpoolFileField.data(),
                                                    kSpoolFileField.size())),
            0u);
  EXPECT_EQ(pages.done_ok, false);
  for (const auto& e : std::filesystem::directory_iterator(
           std::filesystem::temp_directory_path())) {
    EXPECT_EQ(e.path().filename().string().rfind(pages.prefix, 0),
              std::string::npos)
        << e.path() << " left behind";
  }
}

TEST(ExportJobTest, AFullDiskIs507) {
  boost::asio::io_context turns;
  Pages pages;
  pages.break_disk_at = 2;
  std::optional<HttpResponse> answer;
  StartExport(turns, pages.Source(), 11, false,
              [&](HttpResponse r) { answer = std::move(r); });
  turns.poll();
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(answer->result(), http::status::insufficient_storage);
  EXPECT_EQ(pages.written, 2);  // No page after the failure.
  EXPECT_EQ(pages.done_ok, false);
}

TEST(ExportJobTest, APageThatThrowsIsOne500AndTheLoopGoesOn) {
  boost::asio::io_context turns;
  Pages pages;
  pages.throw_at = 2;
  int answers = 0;
  std::optional<HttpResponse> answer;
  StartExport(turns, pages.Source(), 10, false, [&](HttpResponse r) {
    answers++;
    answer = std::move(r);
  });
  EXPECT_NO_THROW(turns.poll());
  EXPECT_EQ(answers, 1);
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(answer->result(), http::status::internal_server_error);
  EXPECT_EQ(pages.written, 2);
}

}  // namespace
}  // namespace canary::server
