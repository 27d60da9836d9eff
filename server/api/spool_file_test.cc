#include "server/api/spool_file.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace canary::server {
namespace {

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(SpoolFileTest, WrittenThenHandedOverToTheResponse) {
  std::string path;
  {
    SpoolFile file;
    ASSERT_EQ(file.Create("canary-spool-test"), std::nullopt);
    file.out() << "id,gas\r\n1,CO\r\n";
    ASSERT_TRUE(file.Close());
    path = file.HandOver();
    EXPECT_EQ(file.path(), "");
  }
  // Handed over: the response streams and removes it, not the spool.
  ASSERT_FALSE(path.empty());
  EXPECT_NE(std::filesystem::path(path).filename().string().find(
                "canary-spool-test-"),
            std::string::npos);
  EXPECT_EQ(Read(path), "id,gas\r\n1,CO\r\n");
  std::filesystem::remove(path);
}

TEST(SpoolFileTest, AFileNeverHandedOverIsRemoved) {
  std::string made;
  {
    SpoolFile file;
    ASSERT_EQ(file.Create("canary-spool-removed"), std::nullopt);
    file.out() << "half an export";
    made = file.path();
    ASSERT_FALSE(made.empty());
    EXPECT_TRUE(std::filesystem::exists(made));
  }  // An exception or a stopping station: the job goes.
  EXPECT_FALSE(std::filesystem::exists(made));

  SpoolFile failed;
  ASSERT_EQ(failed.Create("canary-spool-removed"), std::nullopt);
  failed.Discard();
  EXPECT_EQ(failed.path(), "");
  EXPECT_EQ(failed.HandOver(), "");  // Nothing left to hand over.
}

TEST(SpoolFileTest, NoTemporaryDirectoryIsAClearError) {
  const char* old = getenv("TMPDIR");
  const std::string saved = old ? old : "";
  setenv("TMPDIR", "/nonexistent/canary-spool-test", 1);
  SpoolFile file;
  const auto error = file.Create("canary-spool-test");
  if (old) {
    setenv("TMPDIR", saved.c_str(), 1);
  } else {
    unsetenv("TMPDIR");
  }
  ASSERT_TRUE(error.has_value());
  EXPECT_EQ(error->code, "export_failed");
  EXPECT_NE(error->message.find("cannot create the export file"),
            std::string::npos);
  EXPECT_EQ(file.HandOver(), "");
}

}  // namespace
}  // namespace canary::server
