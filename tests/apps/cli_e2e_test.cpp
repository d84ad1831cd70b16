// The `wallflow` binary end to end: sim, qcurve and sense outputs exist and
// parse; bad input gives one line naming the culprit, a non-zero exit and no
// output folder; SIGINT leaves valid outputs marked interrupted.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/apps/cli_harness.h"

#include <chrono>
#include <csignal>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <fcntl.h>
#include <unistd.h>

namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

using wallflow::testing::CountLines;
using wallflow::testing::Slurp;

class Cli : public wallflow::testing::CliTest {};

TEST_F(Cli, SimWritesParsableOutputs) {
  const Result r = Run("sim --sensor ideal --duration 30s --seed 3 --flow-noise-rel 0.1 --out " + Out("sim"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(Slurp(dir_ / "sim" / "summary.json"));
  EXPECT_EQ(summary["steps"].get<int>(), 600);  // 30 s at the default 20 Hz.
  EXPECT_NEAR(summary["sim_time_s"].get<double>(), 30.0, 1e-9);
  EXPECT_EQ(summary["world"], "corner_room");
  EXPECT_EQ(summary["sensor"], "ideal");
  EXPECT_EQ(summary["seed"], 3);
  EXPECT_EQ(summary["interrupted"], false);
  for (const char* k : {"collisions", "min_clearance_m", "mean_clearance_m", "wall_time_s"}) {
    EXPECT_TRUE(summary.contains(k)) << k;
  }
  const std::string traj = Slurp(dir_ / "sim" / "trajectory.csv");
  EXPECT_EQ(traj.substr(0, traj.find('\n')),
            "t,x,y,z,yaw,q,yaw_rate,mu,theta_r,cost,clearance,collision,valid_fraction,side,"
            "usable_fraction,flow_available,theta_fit,fit_coverage,mu_true,theta_true,"
            "mu_regulation,held,theta_belief,mu_belief");
  EXPECT_EQ(CountLines(traj), 601u);
  EXPECT_TRUE(fs::file_size(dir_ / "sim" / "map.png") > 1000);
  // Same config and seed: the same bytes.
  ASSERT_EQ(Run("sim --sensor ideal --duration 30s --seed 3 --flow-noise-rel 0.1 --out " + Out("sim2")).exit_code, 0);
  EXPECT_EQ(traj, Slurp(dir_ / "sim2" / "trajectory.csv"));
}

TEST_F(Cli, ConfigFileAndOverrides) {
  const std::string cfg = Write("c.yaml", "world: corridor\nduration: 5s\nspeed: 0.8\nrate: 10\n");
  const Result r = Run("sim --config " + cfg + " rate=20 --out " + Out("cfg"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = nlohmann::json::parse(Slurp(dir_ / "cfg" / "summary.json"));
  EXPECT_EQ(s["world"], "corridor");
  EXPECT_EQ(s["steps"], 100);  // 5 s at the overriding 20 Hz, not the file's 10.
  EXPECT_DOUBLE_EQ(s["config"]["speed_m_per_s"].get<double>(), 0.8);
}

TEST_F(Cli, QCurveWritesCurveAndPrintsEquilibria) {
  const Result r = Run("qcurve --theta-r 3pi/2 --out " + Out("q"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = Slurp(dir_ / "q" / "qcurve.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "theta_rad,q");
  EXPECT_EQ(CountLines(csv), 721u);
  EXPECT_TRUE(fs::file_size(dir_ / "q" / "qcurve.png") > 1000);
  // The paper's printed equilibria: pi/6, 5pi/6 unstable; pi/2, 3pi/2 stable.
  EXPECT_THAT(r.out, HasSubstr("0.1667 pi"));
  EXPECT_THAT(r.out, HasSubstr("0.8333 pi"));
  const auto s = nlohmann::json::parse(Slurp(dir_ / "q" / "summary.json"));
  ASSERT_EQ(s["equilibria"].size(), 4u);
  EXPECT_NEAR(s["basin"]["lower_rad"].get<double>(), 5 * M_PI / 6, 1e-6);
  EXPECT_NEAR(s["basin"]["upper_rad"].get<double>(), 13 * M_PI / 6, 1e-6);
}

TEST_F(Cli, SenseWritesCircleAndSummary) {
  const Result r = Run("sense --world long_wall --pose -50,-2,1,0 --velocity 1 --out " + Out("s"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = Slurp(dir_ / "s" / "circle.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "alpha_rad,flow,valid");
  EXPECT_EQ(CountLines(csv), 81u);
  const auto s = nlohmann::json::parse(Slurp(dir_ / "s" / "summary.json"));
  // Wall 2 m away at v = 1 m/s: mu = 0.5 1/s (a 200 m wall from 50 m in: the
  // escaped end rays shift the fit by far less than 1 %).
  EXPECT_NEAR(s["mu"].get<double>(), 0.5, 0.005);
  for (const char* k : {"q", "E", "theta_r", "valid_fraction"}) EXPECT_TRUE(s.contains(k)) << k;
}

TEST_F(Cli, BadInputIsOneLineNamingTheCulprit) {
  ExpectFailure("sim --world atlantis", {"atlantis", "corner_room"});
  ExpectFailure("sim --world " + Out("missing.obj"), {"missing.obj"});
  ExpectFailure("sim --world " + Write("bad.yaml", "meshes: [\n"), {"bad.yaml"});
  ExpectFailure("sim --world " + Write("broken.obj", "v 0 0 0\nf 1 2 9\n"), {"broken.obj"});
  ExpectFailure("sim --config " + Write("cfg.yaml", "speed: [1, 2\n"), {"cfg.yaml"});
  ExpectFailure("sim --config " + Write("cfg2.yaml", "speed: 1\nspede: 2\n"), {"cfg2.yaml:2", "spede"});
  ExpectFailure("sim --duration -5s", {"--duration", "-5s"});
  ExpectFailure("sim --duration soon", {"--duration", "soon"});
  ExpectFailure("sim --speed nan", {"--speed", "nan"});
  ExpectFailure("sim --speed inf", {"--speed", "inf"});
  ExpectFailure("sim --speed 0", {"--speed"});
  ExpectFailure("sim --radius -1", {"--radius"});
  ExpectFailure("sim --start 6,0.1,0", {"--start", "overlaps a wall"});
  ExpectFailure("sim --start 1,2", {"--start"});
  ExpectFailure("sim --sensor sonar", {"--sensor", "sonar"});
  ExpectFailure("sim --bearings 42", {"--bearings"});
  ExpectFailure("sim speeed=2", {"speeed"});
  ExpectFailure("qcurve --theta-r north", {"--theta-r", "north"});
  ExpectFailure("qcurve --theta-r 0 --mask 40:10deg", {"--mask"});
  ExpectFailure("sense --world corner_room --pose 1,2 --velocity 1", {"--pose"});
  ExpectFailure("sense --world corner_room --pose 1,1,1,0 --velocity nan", {"--velocity"});
}

TEST_F(Cli, SigintStopsCleanlyWithValidOutputs) {
  const fs::path out = dir_ / "int";
  // Interrupted once the run is under way (its staging folder exists).
  const auto run = RunAndInterrupt({"sim", "--duration", "12h"}, "int", 300);
  ASSERT_TRUE(run.started);
  ASSERT_TRUE(run.exited);
  EXPECT_EQ(run.exit_code, 0);
  const auto s = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(s["interrupted"], true);
  const std::int64_t steps = s["steps"].get<std::int64_t>();
  EXPECT_GT(steps, 0);
  EXPECT_LT(steps, 864000);
  const std::string traj = Slurp(out / "trajectory.csv");
  EXPECT_EQ(CountLines(traj), static_cast<std::size_t>(steps) + 1);  // Every completed step.
  EXPECT_EQ(traj.back(), '\n');
}

}  // namespace
