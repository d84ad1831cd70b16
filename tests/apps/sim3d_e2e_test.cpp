// `wallflow sim --controller 3d` and `wallflow qcurve --controller 3d` end to end:
// outputs exist and parse for the canyon and the terrain; qcurve lists the closed-form
// equilibria of wall following; bad input gives one line naming the culprit, a
// non-zero exit and no output folder; SIGINT leaves valid outputs marked interrupted.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/apps/cli_harness.h"

#include <chrono>
#include <cmath>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using wallflow::testing::CountLines;
using wallflow::testing::Slurp;

class Cli3D : public wallflow::testing::CliTest {};

/// Checks summary.json's keys and trajectory.csv's shape; returns the summary.
nlohmann::json CheckSimOutputs(const fs::path& out) {
  const auto s = nlohmann::json::parse(Slurp(out / "summary.json"));
  for (const char* key : {"collisions", "steps", "sim_time_s", "min_clearance_m",
                          "mean_clearance_m", "world", "sensor", "seed", "wall_time_s",
                          "interrupted", "controller"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
  EXPECT_EQ(s["controller"], "3d");
  const std::string traj = Slurp(out / "trajectory.csv");
  const std::string header = traj.substr(0, traj.find('\n'));
  for (const char* col : {"t", "x", "y", "z", "yaw", "pitch", "pitch_rate", "altitude",
                          "clearance", "collision", "yaw_rate", "q"}) {
    EXPECT_THAT("," + header + ",", HasSubstr(std::string(",") + col + ",")) << col;
  }
  EXPECT_EQ(CountLines(traj), s["steps"].get<std::size_t>() + 2);  // header + t = 0 + steps
  const std::string png = Slurp(out / "map.png");
  EXPECT_EQ(png.substr(1, 3), "PNG");
  return s;
}

TEST_F(Cli3D, SimInTheCanyonAndOverTheTerrain) {
  Result r = Run("sim --controller 3d --duration 20s --seed 2 --flow-noise-rel 0.116 --out " +
                 Out("canyon"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto s = CheckSimOutputs(dir_ / "canyon");
  EXPECT_EQ(s["world"], "canyon");
  EXPECT_EQ(s["laws"], "both");
  EXPECT_EQ(s["collisions"], 0);
  EXPECT_EQ(s["steps"], 1000);  // 20 s at the default 50 Hz

  r = Run("sim --controller 3d --world terrain --duration 15s --altitude 1.5 --speed 1.2 "
          "--start -80,0,4,0,5deg --out " + Out("terrain"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  s = CheckSimOutputs(dir_ / "terrain");
  EXPECT_EQ(s["laws"], "terrain");
  EXPECT_EQ(s["collisions"], 0);
  EXPECT_NEAR(s["start"][4].get<double>(), 5 * std::numbers::pi / 180, 1e-12);
  EXPECT_NEAR(s["config"]["altitude_m"].get<double>(), 1.5, 0);
}

TEST_F(Cli3D, QCurveListsTheWallFollowingEquilibria) {
  const Result r = Run("qcurve --controller 3d --theta-r 0 --psi 30deg --out " + Out("q"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = nlohmann::json::parse(Slurp(dir_ / "q" / "summary.json"));
  // docs/paper-3d.md: q = pi cos^2 psi sin theta (4 cos theta - 7): zeros 0 (slope
  // -3 pi cos^2 psi, stable) and pi (+11 pi cos^2 psi, unstable).
  const double c2 = 0.75;  // cos^2 30 deg
  ASSERT_EQ(s["equilibria"].size(), 2u);
  for (const auto& e : s["equilibria"]) {
    const double th = e["theta_rad"].get<double>();
    const bool at_zero = std::min(th, 2 * std::numbers::pi - th) < 1e-6;
    EXPECT_TRUE(at_zero || std::abs(th - std::numbers::pi) < 1e-6) << th;
    EXPECT_EQ(e["stable"].get<bool>(), at_zero);
    EXPECT_NEAR(e["slope"].get<double>(), (at_zero ? -3 : 11) * std::numbers::pi * c2, 1e-5);
  }
  EXPECT_THAT(r.out, HasSubstr("stable"));
  const std::string csv = Slurp(dir_ / "q" / "qcurve.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "theta_rad,q");
  EXPECT_EQ(CountLines(csv), 721u);
  EXPECT_EQ(Slurp(dir_ / "q" / "qcurve.png").substr(1, 3), "PNG");
}

TEST_F(Cli3D, BadInputIsOneLineNamingTheCulprit) {
  ExpectFailure("sim --controller 4d", {"--controller", "4d"});
  ExpectFailure("sim --controller 3d --sensor lidar", {"--sensor", "lidar"});
  ExpectFailure("sim --controller 3d --sensor rendered --camera equirect:0x0", {"equirect"});
  ExpectFailure("sim --controller 3d --sensor rendered --flow telepathy", {"--flow", "telepathy"});
  ExpectFailure("sim --controller 3d --camera equirect:64x32", {"--camera", "ideal"});
  ExpectFailure("sim --controller 3d --laws sideways", {"--laws", "sideways"});
  ExpectFailure("sim --controller 3d --sphere-grid 63x32", {"--sphere-grid"});
  ExpectFailure("sim --controller 3d --ground-band 100deg", {"--ground-band"});
  ExpectFailure("sim --wall-band 30deg", {"--wall-band", "--controller 2d"});
  ExpectFailure("sim --controller 3d --height 2", {"--height", "--controller 3d"});
  ExpectFailure("sim --controller 3d --start 1,2,3", {"--start"});
  ExpectFailure("sim --controller 3d --start -90,2,0.05,0", {"--start", "canyon"});
  ExpectFailure("sim --controller 3d --world atlantis", {"atlantis"});
  ExpectFailure("sim --altitude 2", {"--altitude", "--controller 2d"});
  ExpectFailure("qcurve --controller 3d --theta-r 0 --psi 90deg", {"--psi"});
  ExpectFailure("qcurve --controller 3d --theta-r 0 --mask 0:40deg", {"--mask"});
  ExpectFailure("qcurve --theta-r 0 --psi 10deg", {"--psi", "--controller 2d"});
}

TEST_F(Cli3D, SigintStopsCleanlyWithValidOutputs) {
  const fs::path out = dir_ / "int";
  const auto run = RunAndInterrupt(
      {"sim", "--controller", "3d", "--world", "plane", "--duration", "12h"}, "int", 300);
  ASSERT_TRUE(run.started);
  ASSERT_TRUE(run.exited);
  EXPECT_EQ(run.exit_code, 0);
  const auto s = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(s["interrupted"], true);
  const std::int64_t steps = s["steps"].get<std::int64_t>();
  EXPECT_GT(steps, 0);
  EXPECT_LT(steps, 12 * 3600 * 50);
  const std::string traj = Slurp(out / "trajectory.csv");
  EXPECT_EQ(CountLines(traj), static_cast<std::size_t>(steps) + 2);
  EXPECT_EQ(traj.back(), '\n');
}

}  // namespace
