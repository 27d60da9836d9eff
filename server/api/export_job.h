#ifndef CANARY_SERVER_API_EXPORT_JOB_H_
#define CANARY_SERVER_API_EXPORT_JOB_H_

// An export too large to hold in memory (the alarm history, the gas
// readings): written to a spool file a page per turn of the thread that owns
// the database (so robots are not held up between pages), then streamed by
// the HTTP session. One job type for every export: its source says how to
// begin, write a page and end; the job does the file, the turns, the errors
// (503 when the source fails, 507 when the disk does) and the answer.

#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>

#include "common/result.h"
#include "server/api/answer.h"

namespace canary::server {

struct ExportPage {
  int64_t rows = 0;   // Written by this page.
  bool more = false;  // Another page follows.
};

struct ExportSource {
  // In logs and errors: "alarm export", "readings export".
  std::string what;
  // The spool file's name prefix, in the temporary directory.
  std::string spool_prefix = "canary-export";
  // What the answer says it is, and the file name a browser saves it as.
  std::string content_type, filename;
  // Before the first page (a header), after the last (a trailer).
  std::function<void(std::ostream&out)> begin, end;
  // Writes the next page; an error (its source's, e.g. the database) fails
  // the export with 503.
  std::function<Result<ExportPage>(std::ostream& out)> next_page;
  // When the export is answered: ok, and the rows written (for counters
  // and the log).
  std::function<void(bool ok, int64_t rows)> done;
};

// Starts 'source' on 'turns' (each page a handler of its own there);
// 'respond' gets the file, or a JSON error in HTTP/1.'version'. Call on
// 'turns''s thread. What a page throws is a 500 (answer.h).
void StartExport(boost::asio::io_context& turns, ExportSource source,
                 unsigned version, bool keep_alive, Respond respond);

}  // namespace canary::server

#endif  // CANARY_SERVER_API_EXPORT_JOB_H_
