// Outputs appear whole or not at all.
#include "apps/io/outputs.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace wallflow::loop {
namespace {
namespace fs = std::filesystem;

fs::path TempRoot() {
  const fs::path p = fs::temp_directory_path() / ("wallflow_outputs_test_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(OutputDir, AbandonedRunLeavesNoFolder) {
  const fs::path root = TempRoot();
  const fs::path out = root / "run1";
  {
    OutputDir dir(out);
    WriteFileAtomic(dir.Path("summary.json"), "{}");
    EXPECT_FALSE(fs::exists(out));  // Not there until Commit.
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(root));  // Staging folder removed too.
  fs::remove_all(root);
}

TEST(OutputDir, CommitMovesEverythingIntoPlace) {
  const fs::path root = TempRoot();
  const fs::path out = root / "nested" / "run2";
  {
    OutputDir dir(out);
    WriteFileAtomic(dir.Path("a.txt"), "alpha");
    dir.Commit();
  }
  EXPECT_EQ(Slurp(out / "a.txt"), "alpha");
  // Existing folder: files are replaced atomically, nothing else is touched.
  std::ofstream(out / "keep.txt") << "keep";
  {
    OutputDir dir(out);
    WriteFileAtomic(dir.Path("a.txt"), "beta");
  }
  EXPECT_EQ(Slurp(out / "a.txt"), "beta");
  EXPECT_EQ(Slurp(out / "keep.txt"), "keep");
  fs::remove_all(root);
}

TEST(OutputDir, OutIsAFileIsAnError) {
  const fs::path root = TempRoot();
  std::ofstream(root / "file") << "x";
  EXPECT_THROW(OutputDir(root / "file"), std::runtime_error);
  fs::remove_all(root);
}

}  // namespace
}  // namespace wallflow::loop
