// Runs a shell command for a test (xmllint, say) and captures its output.
#ifndef CANARY_TESTS_SUPPORT_SHELL_H_
#define CANARY_TESTS_SUPPORT_SHELL_H_

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace canary::testing {

// Runs 'command' under /bin/sh; its exit status (-1 if it did not exit),
// with its stdout and stderr in 'out'.
inline int RunShell(const std::string& command, std::string* out) {
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  out->clear();
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out->append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace canary::testing

#endif  // CANARY_TESTS_SUPPORT_SHELL_H_
