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
  // An existing folder that is not empty is refused unless forced (--force).
  std::ofstream(out / "keep.txt") << "keep";
  EXPECT_THROW(OutputDir{out}, std::runtime_error);
  SetForceOutputs(true);
  {
    // Abandoned: nothing in the user's folder changes.
    OutputDir dir(out);
    WriteFileAtomic(dir.Path("a.txt"), "beta");
    EXPECT_EQ(Slurp(out / "a.txt"), "alpha");
  }
  EXPECT_EQ(Slurp(out / "a.txt"), "alpha");
  {
    // Committed: files of the same name replaced, nothing else touched.
    OutputDir dir(out);
    WriteFileAtomic(dir.Path("a.txt"), "beta");
    dir.Commit();
  }
  SetForceOutputs(false);
  EXPECT_EQ(Slurp(out / "a.txt"), "beta");
  EXPECT_EQ(Slurp(out / "keep.txt"), "keep");
  for (const auto& e : fs::directory_iterator(out.parent_path())) {
    EXPECT_EQ(e.path().filename(), "run2") << "staging left: " << e.path();
  }
  fs::remove_all(root);
}

TEST(OutputDir, OutIsAFileIsAnError) {
  const fs::path root = TempRoot();
  std::ofstream(root / "file") << "x";
  EXPECT_THROW(OutputDir(root / "file"), std::runtime_error);
  fs::remove_all(root);
}

TEST(OutputDir, StagingNameFitsTheFileNameLimitWhenTheNameDoes) {
  for (const std::size_t n : {1u, 200u, 238u, 245u, 255u}) {
    const std::string name(n, 'a');
    const std::string staging = OutputDir::StagingName(name, 4194304);
    EXPECT_LE(staging.size(), 255u) << n;
    EXPECT_EQ(staging.rfind(".partial-4194304"), staging.size() - 16) << n;
  }
  // Multi-byte UTF-8 names are shortened by whole characters: "é" is 2 bytes.
  std::string accents;
  for (int i = 0; i < 127; ++i) accents += "\xc3\xa9";
  const std::string staging = OutputDir::StagingName(accents, 123);
  EXPECT_LE(staging.size(), 255u);
  const std::string stem = staging.substr(1, staging.rfind(".partial-") - 1);
  EXPECT_EQ(stem.size() % 2, 0u) << "a character was split";
}

TEST(OutputDir, FilesystemRootIsRefused) {
  EXPECT_THROW(CheckNotFilesystemRoot("/"), std::runtime_error);
  EXPECT_THROW(CheckNotFilesystemRoot("/tmp/.."), std::runtime_error);
  EXPECT_NO_THROW(CheckNotFilesystemRoot("/tmp/x"));
}

}  // namespace
}  // namespace wallflow::loop
