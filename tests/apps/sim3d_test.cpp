// The 3D user path as a library: `qcurve --controller 3d` against the closed form of
// docs/paper-3d.md, short `sim --controller 3d` flights over the built-in terrain and
// through the canyon (ground truth from the scene, kinematics from the CSV), the
// per-world default laws, and bad input that must leave no output folder.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "apps/run/qcurve3d_run.h"
#include "apps/run/sim3d_run.h"
#include "control/frames.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {
namespace fs = std::filesystem;

/// docs/paper-3d.md, Section 5: for theta_r = 0, psi_r = psi,
/// q = pi cos^2 psi sin theta (4 cos theta - 7). Written out here, independently of
/// control/single_plane.h.
double ClosedFormWallFollowingQ(double theta, double psi) {
  return kPi * std::cos(psi) * std::cos(psi) * std::sin(theta) * (4 * std::cos(theta) - 7);
}

TEST(QCurve3D, WallFollowingMatchesTheClosedFormAndItsEquilibria) {
  for (double psi : {0.0, 30.0 * kPi / 180}) {
    QCurve3DConfig c;
    c.theta_ref_rad = 0.0;
    c.psi_rad = psi;
    c.points = 360;
    const QCurve3DResult r = ComputeQCurve3D(c);
    ASSERT_EQ(r.theta_rad.size(), 360u);
    // The band quadrature is exact for a single plane and the azimuth sum is exact for
    // the trigonometric polynomials involved (docs/paper-3d.md, Section 3), so only
    // rounding remains: values O(10), 1e-10 leaves a wide margin over ~1e-13.
    constexpr double kTol = 1e-10;
    for (std::size_t j = 0; j < r.theta_rad.size(); ++j) {
      EXPECT_NEAR(r.q[j], ClosedFormWallFollowingQ(r.theta_rad[j], psi), kTol) << r.theta_rad[j];
    }
    // Zeros of sin theta (4 cos theta - 7): theta = 0 and pi only (|7/4| > 1).
    ASSERT_EQ(r.equilibria.size(), 2u) << "psi " << psi;
    const double c2 = std::cos(psi) * std::cos(psi);
    // FindEquilibria brackets on a 1440-point scan and refines; slopes by central
    // differences (h = 1e-5 rad in control/qcurve.cpp): 1e-6 covers both.
    constexpr double kRootTol = 1e-6, kSlopeTol = 1e-5;
    bool saw0 = false, saw_pi = false;
    for (const auto& e : r.equilibria) {
      const double th = e.theta_rad;
      if (std::min(th, kTwoPi - th) < kRootTol) {
        saw0 = true;
        EXPECT_TRUE(e.stable);
        EXPECT_NEAR(e.slope, -3 * kPi * c2, kSlopeTol);  // d/dtheta at 0: pi c^2 (4 - 7)
      } else {
        EXPECT_NEAR(th, kPi, kRootTol);
        saw_pi = true;
        EXPECT_FALSE(e.stable);
        EXPECT_NEAR(e.slope, 11 * kPi * c2, kSlopeTol);  // at pi: -pi c^2 (-4 - 7)
      }
    }
    EXPECT_TRUE(saw0 && saw_pi);
    EXPECT_NEAR(r.slope_at_theta_r, -3 * kPi * c2, kSlopeTol);
    // Basin of 0: the whole circle but the unstable pi.
    ASSERT_TRUE(r.basin.has_value()) << r.basin_note;
    EXPECT_NEAR(r.basin->upper_rad - r.basin->lower_rad, kTwoPi, 1e-5);
  }
}

TEST(QCurve3D, RejectsPlanesEdgeOnAndBadGrids) {
  QCurve3DConfig c;
  c.psi_rad = kPi / 2;
  EXPECT_THROW(ComputeQCurve3D(c), std::invalid_argument);
  c.psi_rad = 0;
  c.psi_ref_rad = -2.0;
  EXPECT_THROW(ComputeQCurve3D(c), std::invalid_argument);
  c.psi_ref_rad.reset();
  c.n_azimuth = 30;
  EXPECT_THROW(ComputeQCurve3D(c), std::invalid_argument);
}

class Sim3D : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wallflow_sim3d_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::vector<std::vector<std::string>> ReadCsv(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

std::size_t Column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  ADD_FAILURE() << "no column " << name;
  return 0;
}

TEST_F(Sim3D, TerrainFlightKeepsGroundClearanceWithinBounds) {
  Sim3DConfig c;
  c.world = "terrain";
  c.duration_s = 30;
  SimRunOptions o;
  o.out_dir = dir_ / "t";
  const auto j = RunSim3D(c, o);
  EXPECT_EQ(j["laws"], "terrain");
  EXPECT_EQ(j["controller"], "3d");
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_EQ(j["steps"], 1500);
  EXPECT_FALSE(j["interrupted"].get<bool>());
  ASSERT_TRUE(fs::exists(o.out_dir / "map.png"));
  const auto rows = ReadCsv(o.out_dir / "trajectory.csv");
  ASSERT_EQ(rows.size(), 1502u);  // header + t = 0 + 1500 steps
  const auto& h = rows[0];
  const std::size_t it = Column(h, "t"), iz = Column(h, "z"), ip = Column(h, "pitch"),
                    ia = Column(h, "altitude"), iy = Column(h, "yaw");
  // Altitude (the scene's ray straight down, ground truth) after a 5 s transient.
  // docs/paper-3d.md measured [0.84, 1.23] m for 150 s from this start at 1 m/s;
  // [0.7, 1.4] m (desired 1 m) allows for the sampling of this shorter flight while
  // still failing a law that loses the ground (or one that is off: the terrain rises
  // and falls by ~2.5 m).
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const double t = std::stod(rows[k][it]), alt = std::stod(rows[k][ia]);
    if (t >= 5.0) {
      EXPECT_GT(alt, 0.7) << "t " << t;
      EXPECT_LT(alt, 1.4) << "t " << t;
    }
    EXPECT_EQ(std::stod(rows[k][iy]), 0.0);  // pitch law only: the yaw is held
  }
  // Kinematics of the CSV: z_dot = v sin(pitch) (vehicle_3d.h). With the pitch rate
  // held over a step, the mean of sin(pitch) over the step is the midpoint value to
  // O(dt^2 pitch_rate^2) ~ 1e-4 relative; the z values carry 9 digits.
  const double dt = 1.0 / c.rate_hz;
  for (std::size_t k = 1; k + 1 < rows.size(); ++k) {
    const double dz = std::stod(rows[k + 1][iz]) - std::stod(rows[k][iz]);
    const double mid = 0.5 * (std::stod(rows[k + 1][ip]) + std::stod(rows[k][ip]));
    EXPECT_NEAR(dz / dt, c.speed_m_per_s * std::sin(mid), 2e-3) << "row " << k;
  }
}

TEST_F(Sim3D, CanyonFlightWithBothLawsIsCollisionFreeAndDeterministic) {
  Sim3DConfig c;  // canyon by default: both laws
  c.duration_s = 20;
  c.flow_noise_rel = 0.116;
  c.seed = 5;
  SimRunOptions o;
  o.out_dir = dir_ / "a";
  const auto j = RunSim3D(c, o);
  EXPECT_EQ(j["laws"], "both");
  EXPECT_EQ(j["world"], "canyon");
  EXPECT_EQ(j["collisions"], 0);
  // The canyon is 6 m wide: the nearest surface is never more than 3 m away, and the
  // loop kept it above the radius (no collision).
  EXPECT_GT(j["min_clearance_m"].get<double>(), c.radius_m);
  EXPECT_LE(j["mean_clearance_m"].get<double>(), 3.0);
  for (const char* key : {"collisions", "steps", "sim_time_s", "min_clearance_m",
                          "mean_clearance_m", "world", "sensor", "seed", "wall_time_s",
                          "interrupted", "controller"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  o.out_dir = dir_ / "b";
  RunSim3D(c, o);
  std::ifstream fa(dir_ / "a" / "trajectory.csv"), fb(dir_ / "b" / "trajectory.csv");
  std::stringstream sa, sb;
  sa << fa.rdbuf();
  sb << fb.rdbuf();
  EXPECT_EQ(sa.str(), sb.str());  // same inputs, same bits
}

TEST_F(Sim3D, StopsWhenAskedWithValidOutputs) {
  Sim3DConfig c;
  c.world = "plane";
  c.duration_s = 3600;
  SimRunOptions o;
  o.out_dir = dir_ / "i";
  int polls = 0;
  o.should_stop = [&polls] { return ++polls > 100; };
  const auto j = RunSim3D(c, o);
  EXPECT_TRUE(j["interrupted"].get<bool>());
  EXPECT_EQ(j["steps"], 100);
  EXPECT_EQ(ReadCsv(o.out_dir / "trajectory.csv").size(), 102u);
}

TEST(Sim3DLaws, DefaultsPerWorld) {
  EXPECT_EQ(ResolveLaws3D(Laws3D::kAuto, worlds::MakeBuiltinWorld("canyon")), Laws3D::kBoth);
  EXPECT_EQ(ResolveLaws3D(Laws3D::kAuto, worlds::MakeBuiltinWorld("terrain")), Laws3D::kTerrain);
  EXPECT_EQ(ResolveLaws3D(Laws3D::kAuto, worlds::MakeBuiltinWorld("plane")), Laws3D::kTerrain);
  EXPECT_EQ(ResolveLaws3D(Laws3D::kAuto, worlds::MakeBuiltinWorld("long_wall")), Laws3D::kWall);
  EXPECT_EQ(ResolveLaws3D(Laws3D::kWall, worlds::MakeBuiltinWorld("canyon")), Laws3D::kWall);
  EXPECT_THROW(ParseLaws3D("sideways", "--laws"), std::invalid_argument);
}

TEST_F(Sim3D, BadInputThrowsAndLeavesNoFolder) {
  SimRunOptions o;
  o.out_dir = dir_ / "bad";
  auto expect_throw = [&](const Sim3DConfig& c) {
    EXPECT_THROW(RunSim3D(c, o), std::invalid_argument);
    EXPECT_FALSE(fs::exists(o.out_dir));
  };
  Sim3DConfig c;
  c.sensor = "lidar";
  expect_throw(c);
  c = {};
  c.sensor = "rendered";
  c.camera = "equirect:0x0";
  expect_throw(c);
  c = {};
  c.n_azimuth = 62;
  expect_throw(c);
  c = {};
  c.altitude_m = 0;
  expect_throw(c);
  c = {};
  c.ground_band_rad = 0.05;  // keeps 0 of the 32 elevations
  expect_throw(c);
  try {
    ValidateSim3DConfig(c);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--ground-band"), std::string::npos) << e.what();
  }
  c = {};
  c.wall_band_rad = 1.6;  // beyond pi/2
  expect_throw(c);
  c = {};
  c.flow_noise_rad_per_s = 0.1;
  c.flow_noise_rel = 0.1;
  expect_throw(c);
  c = {};
  c.world = "terrain";
  {
    // The built-in start is 1 m above the ground: 5 cm above it is within --radius.
    const double ground_z = worlds::MakeBuiltinWorld("terrain").start.p_WB.z() - 1.0;
    c.start_p_W = Eigen::Vector3d(-80, 0, ground_z + 0.05);
  }
  expect_throw(c);
  c = {};
  c.start_pitch_rad = 2.0;
  c.start_p_W = Eigen::Vector3d(-90, 2, 1);
  expect_throw(c);
}

}  // namespace
}  // namespace wallflow::loop
