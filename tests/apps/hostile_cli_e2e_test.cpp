// The `wallflow` binary against careless or hostile input: values beyond their
// physical range name the limit, outputs never land outside --out or in a
// folder the user did not hand over, SIGTERM and SIGHUP stop like Ctrl-C, and
// staging folders of dead runs do not accumulate.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <vector>
#include <string>

#include "tests/apps/cli_harness.h"

namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using wallflow::testing::CountLines;
using wallflow::testing::Slurp;

class Hostile : public wallflow::testing::CliTest {
 protected:
  /// Names in dir_ that look like staging folders or partial files.
  std::vector<std::string> Leftovers(const fs::path& where) const {
    std::vector<std::string> found;
    for (const auto& e : fs::recursive_directory_iterator(where)) {
      const std::string n = e.path().filename().string();
      if (n.find(".partial") != std::string::npos || n.find(".tmp-") != std::string::npos) {
        found.push_back(e.path().string());
      }
    }
    return found;
  }
};

TEST_F(Hostile, NumericOptionsBeyondTheirRangeNameTheLimit) {
  ExpectFailure("sim --speed 1e300", {"--speed", "kMaxSpeed"});
  ExpectFailure("sim --rate 1e9", {"--rate", "kMaxRate"});
  ExpectFailure("sim --bearings 100000000", {"--bearings", "kMaxBearings"});
  ExpectFailure("sim --sensor rendered --flow-threads 100000", {"--flow-threads", "kMaxThreads"});
  ExpectFailure("sim --start 1e300,1,0", {"--start", "kMaxWorldCoordinate_m"});
  ExpectFailure("render --pose=-1e300,0,1,0", {"--pose", "kMaxWorldCoordinate_m"});
  ExpectFailure("render --pose=1,1,1,1e300deg", {"--pose", "kMaxAngle_rad"});
  ExpectFailure("sim --duration 1e-300", {"--duration", "kMinDuration_s"});
  ExpectFailure("sim --duration 1e300h", {"--duration", "kMaxDuration_s"});
  // Within the duration limits but shorter than one step at 20 Hz.
  ExpectFailure("sim --duration 0.01", {"--duration", "no control step"});
  ExpectFailure("sim --controller 3d --world canyon --duration 0.001", {"--duration", "no control step"});
}

TEST_F(Hostile, TriangleLimitHasAnExplicitOverride) {
  // corner_room has more than 2 triangles: the lowered limit refuses it and
  // names the option; the override itself has a ceiling.
  ExpectFailure("sim --sensor ideal --duration 1s --max-triangles 2", {"--max-triangles", "limit of 2"});
  ExpectFailure("sim --controller 3d --world canyon --duration 1s --max-triangles 2",
                {"--max-triangles", "limit of 2"});
  ExpectFailure("render --world corner_room --pose 6,1,1,0 --max-triangles 2",
                {"--max-triangles", "limit of 2"});
  ExpectFailure("render --pose 6,1,1,0 --max-triangles 2e9", {"--max-triangles", "kMaxTrianglesOverride"});
  const Result ok = Run("sim --sensor ideal --duration 1s --no-map --max-triangles 1000000000 --out " +
                        (dir_ / "ok").string());
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

TEST_F(Hostile, SenseOnAWallIsAClearError) {
  // corner_room's south wall is the plane y = 0 (docs/worlds.md).
  ExpectFailure("sense --world corner_room --velocity 1 --pose 5,0,1,0", {"--pose", "kMinSenseClearance_m"});
}

TEST_F(Hostile, TruncatedPngGivesOnlyOurLine) {
  // libpng used to print "libpng error: Read Error" before our message.
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(64, 64, CV_8UC1, cv::Scalar(7)), png));
  png.resize(png.size() / 2);
  const fs::path path = dir_ / "trunc.png";
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(png.data()),
                                             static_cast<std::streamsize>(png.size()));
  ExpectFailure("flow --frames " + path.string() + " " + path.string(), {"trunc.png"});
}

TEST_F(Hostile, FilesystemRootIsNeverAnOutputFolder) {
  for (const char* root : {"/", "/tmp/..", "//"}) {
    const Result r = Run(std::string("sim --duration 1s --out ") + root);
    EXPECT_NE(r.exit_code, 0) << root;
    EXPECT_EQ(CountLines(r.err), 1u) << r.err;
    EXPECT_THAT(r.err, HasSubstr("filesystem root")) << root;
  }
  EXPECT_FALSE(fs::exists("/trajectory.csv"));
  EXPECT_FALSE(fs::exists("/summary.json"));
  const Result b = Run("bench --jobs 1 --out /tmp/..");
  EXPECT_NE(b.exit_code, 0);
  EXPECT_THAT(b.err, HasSubstr("filesystem root"));
  EXPECT_FALSE(fs::exists("/results.jsonl"));
}

TEST_F(Hostile, ExistingFolderIsRefusedUnlessForcedAndNeverHoldsPartialFiles) {
  const fs::path mine = dir_ / "mine";
  fs::create_directories(mine);
  std::ofstream(mine / "notes.txt") << "the user's own file\n";
  std::ofstream(mine / "summary.json") << "{}";
  const Result refused = Run("sim --duration 2s --out " + mine.string());
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_THAT(refused.err, HasSubstr("--force"));
  EXPECT_EQ(Slurp(mine / "summary.json"), "{}");

  const Result forced = Run("sim --duration 2s --force --out " + mine.string());
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_EQ(Slurp(mine / "notes.txt"), "the user's own file\n");
  EXPECT_EQ(nlohmann::json::parse(Slurp(mine / "summary.json"))["steps"], 40);
  EXPECT_THAT(Leftovers(dir_), ::testing::IsEmpty());

  // Killed mid-run (no unwinding): nothing partial in the user's folder.
  const auto killed = RunAndInterrupt({"sim", "--duration", "12h", "--force", "--no-progress"},
                                      "mine", 300, SIGKILL);
  EXPECT_TRUE(killed.started);
  EXPECT_FALSE(killed.exited);
  for (const auto& e : fs::directory_iterator(mine)) {
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
  }
  // The next run in the same place removes the dead run's staging folder.
  const Result next = Run("sim --duration 1s --force --out " + mine.string());
  ASSERT_EQ(next.exit_code, 0) << next.err;
  EXPECT_THAT(next.err, HasSubstr("staging folder of a run that is gone"));
  EXPECT_THAT(Leftovers(dir_), ::testing::IsEmpty());
}

TEST_F(Hostile, StaleFolderOfALiveProcessOrNotOursIsKept) {
  // A folder named like staging but without our marker, and one of a live PID.
  fs::create_directories(dir_ / ".x.partial-1");  // PID 1 is alive.
  fs::create_directories(dir_ / ".y.partial-999999999");
  const Result r = Run("sim --duration 1s --out " + Out("run"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / ".x.partial-1"));
  EXPECT_TRUE(fs::exists(dir_ / ".y.partial-999999999")) << "no marker: not ours";
}

TEST_F(Hostile, LongOutputNameThatFitsTheFileNameLimitWorks) {
  const std::string name(245, 'n');
  const Result r = Run("sim --duration 1s --out " + Out(name));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / name / "summary.json"));
  EXPECT_THAT(Leftovers(dir_), ::testing::IsEmpty());
}

TEST_F(Hostile, SigtermAndSighupStopLikeCtrlC) {
  for (const int sig : {SIGTERM, SIGHUP}) {
    const std::string name = "sig" + std::to_string(sig);
    const auto r = RunAndInterrupt({"sim", "--duration", "12h", "--no-progress"}, name, 300, sig);
    ASSERT_TRUE(r.started) << sig;
    EXPECT_TRUE(r.exited) << "killed by signal " << sig;
    const auto summary = nlohmann::json::parse(Slurp(dir_ / name / "summary.json"));
    EXPECT_EQ(summary["interrupted"], true) << sig;
    const std::string traj = Slurp(dir_ / name / "trajectory.csv");
    EXPECT_EQ(CountLines(traj), summary["steps"].get<std::size_t>() + 1) << sig;
  }
}

}  // namespace
