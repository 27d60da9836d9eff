// A fixture for tests that run one of the command-line tools as a user
// does: a scratch directory per test (kept when the test fails, to look
// at), files written into it, and the tool run to completion with its
// output captured.
#ifndef CANARY_TESTS_SUPPORT_TOOL_TEST_H_
#define CANARY_TESTS_SUPPORT_TOOL_TEST_H_

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/station_process.h"

namespace canary::testing {

class ToolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("canary-tool-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }
  // Runs build/bin/'program' with 'args' for at most 300 s; its exit
  // status (-1 on timeout), and its stdout and stderr in 'output'.
  int RunTool(const std::string& program, const std::vector<std::string>& args,
              std::string* output) {
    const std::string log = (dir_ / (program + ".out")).string();
    ChildProcess child(BinDir() + "/" + program, args, log);
    const auto status = child.Wait(300);
    std::ifstream in(log);
    std::stringstream s;
    s << in.rdbuf();
    *output = s.str();
    return status.value_or(-1);
  }
  // Writes 'text' to 'name' in the scratch directory; its path.
  std::string Write(const std::string& name, const std::string& text) {
    const std::filesystem::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::filesystem::path dir_;
};

}  // namespace canary::testing

#endif  // CANARY_TESTS_SUPPORT_TOOL_TEST_H_
