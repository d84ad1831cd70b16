// `wallflow sim` on the rendered sensor end to end: the no-argument default is
// the rendered corner room; SIGINT during a rendered run leaves valid outputs.
#include <gtest/gtest.h>

#include "tests/apps/cli_harness.h"

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace {
namespace fs = std::filesystem;
using wallflow::testing::CountLines;
using wallflow::testing::Slurp;

class SimRendered : public wallflow::testing::CliTest {};

TEST_F(SimRendered, ShortDefaultRunIsTheRenderedCornerRoomWithVideo) {
  const fs::path out = dir_ / "run";
  const std::string cmd = std::string("'") + WALLFLOW_EXE + "' sim --duration 5s --video --out '" +
                          out.string() + "' > '" + (dir_ / "stdout").string() + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << Slurp(dir_ / "stdout");
  const auto s = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(s["sensor"], "rendered");
  EXPECT_EQ(s["world"], "corner_room");
  EXPECT_EQ(s["steps"], 100);
  EXPECT_EQ(s["interrupted"], false);
  EXPECT_EQ(s["video_frames"], 100);
  EXPECT_EQ(CountLines(Slurp(out / "trajectory.csv")), 101u);
  // An MPEG-4 file: the 'ftyp' box at byte 4.
  const std::string video = Slurp(out / "video.mp4");
  ASSERT_GT(video.size(), 1000u);
  EXPECT_EQ(video.substr(4, 4), "ftyp");
  EXPECT_TRUE(fs::exists(out / "map.png"));
}

TEST_F(SimRendered, SigintDuringARenderedRunLeavesValidOutputs) {
  const fs::path out = dir_ / "int";
  const auto run = RunAndInterrupt(
      {"sim", "--sensor", "rendered", "--world", "gaps", "--duration", "1h"}, "int", 500);
  ASSERT_TRUE(run.started);
  ASSERT_TRUE(run.exited);
  EXPECT_EQ(run.exit_code, 0);
  const auto s = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(s["interrupted"], true);
  EXPECT_EQ(s["sensor"], "rendered");
  const std::int64_t steps = s["steps"].get<std::int64_t>();
  EXPECT_GT(steps, 0);
  EXPECT_LT(steps, 72000);
  const std::string traj = Slurp(out / "trajectory.csv");
  EXPECT_EQ(CountLines(traj), static_cast<std::size_t>(steps) + 1);
  EXPECT_EQ(traj.back(), '\n');
  EXPECT_TRUE(fs::exists(out / "map.png"));
  // Nothing half-written left behind: no staging folder or partial file.
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
  }
}

}  // namespace
