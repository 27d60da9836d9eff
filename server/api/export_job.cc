#include "server/api/export_job.h"

#include <boost/asio/post.hpp>
#include <memory>
#include <utility>

#include "common/logging.h"
#include "server/api/spool_file.h"

namespace canary::server {
namespace {

namespace http = boost::beast::http;

struct Job {
  boost::asio::io_context* turns = nullptr;
  ExportSource source;
  unsigned version = 11;
  bool keep_alive = false;
  Respond respond;
  SpoolFile file;
  int64_t rows = 0;
};

void Fail(Job& job, http::status status, const std::string& message) {
  job.file.Discard();
  CANARY_LOG(Error) << job.source.what << " failed: " << message;
  if (job.source.done) job.source.done(false, job.rows);
  job.respond(ErrorResponse(status, "export_failed", message, job.version,
                            job.keep_alive));
}

constexpr const char* kDiskFull =
    "cannot write the export file (is the disk full?)";

void Continue(std::shared_ptr<Job> job) {
  auto page = job->source.next_page(job->file.out());
  if (!page) {
    return Fail(*job, http::status::service_unavailable, page.error().message);
  }
  job->rows += page->rows;
  if (!job->file.out()) {
    return Fail(*job, http::status::insufficient_storage, kDiskFull);
  }
  if (page->more) {
    boost::asio::post(*job->turns, [job] {
      AnswerOrFail(job->source.what, job->version, job->respond,
                   [&] { Continue(job); });
    });
    return;
  }
  if (job->source.end) job->source.end(job->file.out());
  if (!job->file.Close()) {
    return Fail(*job, http::status::insufficient_storage, kDiskFull);
  }
  if (job->source.done) job->source.done(true, job->rows);
  job->respond(SpoolFileResponse(job->source.content_type, job->file.HandOver(),
                                 job->source.filename, job->version,
                                 job->keep_alive));
}

}  // namespace

void StartExport(boost::asio::io_context& turns, ExportSource source,
                 unsigned version, bool keep_alive, Respond respond) {
  auto job = std::make_shared<Job>();
  job->turns = &turns;
  job->source = std::move(source);
  job->version = version;
  job->keep_alive = keep_alive;
  job->respond = std::move(respond);
  if (auto e = job->file.Create(job->source.spool_prefix)) {
    if (job->source.done) job->source.done(false, 0);
    return job->respond(ErrorResponse(http::status::service_unavailable,
                                      e->code, e->message, version,
                                      keep_alive));
  }
  if (job->source.begin) job->source.begin(job->file.out());
  Continue(std::move(job));
}

}  // namespace canary::server
