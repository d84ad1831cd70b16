// `wallflow sim --controller 3d` and `wallflow qcurve --controller 3d` end to end:
// outputs exist and parse for the canyon and the terrain; qcurve lists the closed-form
// equilibria of wall following; bad input gives one line naming the culprit, a
// non-zero exit and no output folder; SIGINT leaves valid outputs marked interrupted.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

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

struct Result {
  int exit_code;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::size_t CountLines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

class Cli3D : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wallflow_sim3d_e2e_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) {
    const std::string cmd = std::string("'") + WALLFLOW_EXE + "' " + args + " > '" +
                            (dir_ / "stdout").string() + "' 2> '" + (dir_ / "stderr").string() +
                            "' < /dev/null";
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(dir_ / "stdout"),
            Slurp(dir_ / "stderr")};
  }
  std::string Out(const std::string& name) const { return (dir_ / name).string(); }
  void ExpectFailure(const std::string& args, const std::vector<std::string>& culprits) {
    const fs::path out = dir_ / "out_bad";
    const Result r = Run(args + " --out '" + out.string() + "'");
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(CountLines(r.err), 1u) << args << "\n" << r.err;
    for (const auto& c : culprits) EXPECT_THAT(r.err, HasSubstr(c)) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
    for (const auto& e : fs::directory_iterator(dir_)) {
      EXPECT_EQ(e.path().filename().string().find(".out_bad"), std::string::npos)
          << "staging folder left: " << e.path();
    }
  }
  fs::path dir_;
};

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
  ExpectFailure("sim --controller 3d --sensor rendered", {"--sensor", "rendered"});
  ExpectFailure("sim --controller 3d --laws sideways", {"--laws", "sideways"});
  ExpectFailure("sim --controller 3d --sphere-grid 63x32", {"--sphere-grid"});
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
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::dup2(devnull, 2);
    ::execl(WALLFLOW_EXE, WALLFLOW_EXE, "sim", "--controller", "3d", "--world", "plane",
            "--duration", "12h", "--out", out.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  bool started = false;
  while (!started && std::chrono::steady_clock::now() < deadline) {
    for (const auto& e : fs::directory_iterator(dir_)) {
      if (e.path().filename().string().rfind(".int.partial", 0) == 0) started = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(started);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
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
