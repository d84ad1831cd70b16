// Outputs appear whole or not at all: the output folder, atomic files, and the
// trajectory and summary every closed-loop run writes (apps/io/run_writer.h).
#include "apps/io/outputs.h"
#include "apps/io/run_writer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include <fmt/format.h>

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

// 10,000 rows of about 30 bytes are several times the 64 KiB buffer, so the file
// is written in pieces; what ends up in trajectory.csv must be the header and
// every row in order, byte for byte (the reference: the same strings concatenated).
TEST(RunWriter, TrajectoryIsHeaderThenEveryRowInOrder) {
  const fs::path root = TempRoot();
  const fs::path final_dir = root / "run";
  std::string expected = "t,x,y\n";
  {
    OutputDir out(final_dir);
    RunWriter writer(out, "t,x,y\n");
    for (int k = 0; k < 10000; ++k) {
      const std::string row = fmt::format("{:.4f},{:.9g},{:.9g}\n", 0.05 * k, 1.0 / (k + 1), -3.5 * k);
      expected += row;
      writer.AddRow(row);
    }
    // Streaming: only the hidden partial file exists until the trajectory is closed.
    EXPECT_FALSE(fs::exists(out.Path("trajectory.csv")));
    EXPECT_TRUE(fs::exists(out.Path(".trajectory.csv.partial")));
    writer.CloseTrajectory();
    EXPECT_FALSE(fs::exists(out.Path(".trajectory.csv.partial")));
    nlohmann::ordered_json j;
    j["steps"] = 10000;
    writer.WriteSummary(j);
    out.Commit();
  }
  ASSERT_GT(expected.size(), std::size_t{4} << 16);
  EXPECT_EQ(Slurp(final_dir / "trajectory.csv"), expected);
  EXPECT_EQ(Slurp(final_dir / "summary.json"), "{\n  \"steps\": 10000\n}\n");
  fs::remove_all(root);
}

TEST(RunWriter, AbandonedRunLeavesNoFolder) {
  const fs::path root = TempRoot();
  {
    OutputDir out(root / "run");
    RunWriter writer(out, "t\n");
    writer.AddRow("0\n");
  }  // neither closed nor committed: as when a run throws
  EXPECT_TRUE(fs::is_empty(root));
  fs::remove_all(root);
}

TEST(RunWriter, SharedSummaryKeysInOrder) {
  nlohmann::ordered_json j;
  j["collisions"] = 0;
  AddRunKeys(j, "gaps", "rendered", 7, 1.5, true);
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items()) keys.push_back(key);
  EXPECT_EQ(keys, (std::vector<std::string>{"collisions", "world", "sensor", "seed", "wall_time_s",
                                            "interrupted"}));
  EXPECT_EQ(j["world"], "gaps");
  EXPECT_EQ(j["seed"], 7);
  EXPECT_EQ(j["interrupted"], true);
}

}  // namespace
}  // namespace wallflow::loop
