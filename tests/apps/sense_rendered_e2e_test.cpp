// `wallflow sense --sensor rendered` and `wallflow sense --frames` end to end:
// the rendered circle flow against the ideal sensor's (an independent ray-cast
// reference), and a pure yaw between two rendered image files removed by the
// gyro reading (the rotational circle flow of a yaw rate w_z is -w_z on every
// bearing, a closed form).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "render/image_io.h"
#include "tests/apps/cli_harness.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "vision/camera_model.h"
#include "worlds/world.h"

namespace {
namespace fs = std::filesystem;
namespace render = wallflow::render;
namespace vision = wallflow::vision;
namespace worlds = wallflow::worlds;
using ::testing::HasSubstr;

using wallflow::testing::Slurp;

struct Circle {
  std::vector<double> alpha, flow;
  std::vector<int> valid;
};

Circle ReadCircle(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "alpha_rad,flow,valid") << p;
  Circle c;
  while (std::getline(f, line)) {
    double a = 0, v = 0;
    int ok = 0;
    char c1 = 0, c2 = 0;
    std::istringstream s(line);
    s >> a >> c1 >> v >> c2 >> ok;
    EXPECT_TRUE(s && c1 == ',' && c2 == ',') << p << ": " << line;
    c.alpha.push_back(a);
    c.flow.push_back(v);
    c.valid.push_back(ok);
  }
  return c;
}

double ValidFraction(const Circle& c) {
  double n = 0;
  for (int v : c.valid) n += v;
  return n / static_cast<double>(c.valid.size());
}

class SenseRendered : public wallflow::testing::CliTest {
 protected:
  /// Renders the corridor at its start pose and after a pure yaw of yaw_rad,
  /// through camera, into two grey PNGs; returns their paths.
  std::pair<std::string, std::string> RenderYawPair(const std::string& camera, double yaw_rad) {
    const worlds::World world = worlds::LoadWorld("corridor");
    const render::Scene scene(world.meshes, world.materials);
    const vision::CameraRig rig{vision::CameraModel::Parse(camera), Eigen::Matrix3d::Identity()};
    const render::Renderer renderer(scene, rig);
    Eigen::Isometry3d X_WB0 = Eigen::Isometry3d::Identity();
    X_WB0.translation() = world.start.p_WB;
    X_WB0.linear() = Eigen::AngleAxisd(world.start.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Isometry3d X_WB1 = X_WB0;
    X_WB1.linear() = X_WB0.linear() * Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const std::string a = Out("a.png"), b = Out("b.png");
    render::WritePng(a, renderer.Render(X_WB0).grey);
    render::WritePng(b, renderer.Render(X_WB1).grey);
    return {a, b};
  }

};

// Corridor start pose (1 m from the left wall), 1 m/s, the rendered sensor's
// default camera with DIS medium. docs/vision-accuracy.md measures this row at
// 3.8 % circle RMS without yaw and 4.9 % with a 0.5 rad/s yaw, 96 % valid; the
// bounds (8 %, 90 %) leave about a factor 2 for DIS's data-dependent error
// (e.g. a different pose sampling other texture) while still failing if the
// derotation, the resampling or the comparison were wrong (a sign error in
// derotation alone gives ~100 %: 2 x 0.5 rad/s against a mean |flow| near 0.5 1/s).
constexpr double kRmsFractionBound = 0.08;
constexpr double kValidFractionBound = 0.90;

TEST_F(SenseRendered, MatchesTheIdealSensorInTheCorridor) {
  for (const std::string yaw : {"0", "0.5"}) {
    const std::string pose = " --world corridor --pose 5,0.25,1,0 --velocity 1 --angular-velocity 0,0," + yaw;
    const Result r = Run("sense --sensor rendered --camera cylinder:360x48:60 --flow dis-medium" + pose +
                         " --out " + Out("r" + yaw));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const Result ri = Run("sense --sensor ideal" + pose + " --out " + Out("i" + yaw));
    ASSERT_EQ(ri.exit_code, 0) << ri.err;
    const fs::path d = dir_ / ("r" + yaw);
    for (const char* f : {"frame0.png", "frame1.png", "flow.png", "circle.png"}) {
      EXPECT_GT(fs::file_size(d / f), 500u) << f;
    }
    const Circle m = ReadCircle(d / "circle.csv");
    const Circle ideal = ReadCircle(dir_ / ("i" + yaw) / "circle.csv");
    ASSERT_EQ(m.flow.size(), 80u);
    ASSERT_EQ(ideal.flow.size(), 80u);
    double sq = 0, abs_sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < m.flow.size(); ++i) {
      EXPECT_DOUBLE_EQ(m.alpha[i], ideal.alpha[i]);
      if (!m.valid[i] || !ideal.valid[i]) continue;
      sq += (m.flow[i] - ideal.flow[i]) * (m.flow[i] - ideal.flow[i]);
      abs_sum += std::abs(ideal.flow[i]);
      ++n;
    }
    ASSERT_GT(n, 0);
    const double rms_fraction = std::sqrt(sq / n) / (abs_sum / n);
    EXPECT_LT(rms_fraction, kRmsFractionBound) << "yaw " << yaw;
    EXPECT_GT(ValidFraction(m), kValidFractionBound) << "yaw " << yaw;
    const auto s = nlohmann::json::parse(Slurp(d / "summary.json"));
    EXPECT_NEAR(s["rms_fraction_vs_ideal"].get<double>(), rms_fraction, 1e-9);
    EXPECT_EQ(s["compared_bearings"].get<int>(), n);
    EXPECT_NEAR(s["valid_fraction"].get<double>(), ValidFraction(m), 1e-12);
    EXPECT_EQ(s["flow_method"], "dis-medium");
    // mu is a fit to the circle flow: it follows the ideal sensor's mu to within
    // twice the circle RMS bound (a loose bound; measured within 15 %).
    const auto si = nlohmann::json::parse(Slurp(dir_ / ("i" + yaw) / "summary.json"));
    EXPECT_NEAR(s["mu"].get<double>(), si["mu"].get<double>(),
                kRmsFractionBound * si["mu"].get<double>() * 2);
  }
}

// A pure yaw of w = 1 rad/s over dt = 0.05 s (2.9 px on the 360 px cylinder).
// Without derotation every valid bearing sees -w (the closed form); with
// --gyro 0,0,w the residual is DIS's error only: 0.1-0.2 px mean endpoint error
// on this camera (docs/vision-accuracy.md) is 0.03-0.07 rad/s at this dt, so an
// RMS bound of 0.15 rad/s (15 % of w) holds it with margin, and the mean bound
// on the non-derotated run is the same.
TEST_F(SenseRendered, FramesWithAPureYawDerotateToZero) {
  const double w = 1.0, dt = 0.05;
  constexpr double kResidualBound_rad_per_s = 0.15;
  const auto [a, b] = RenderYawPair("cylinder:360x48:60", w * dt);
  const std::string common = "sense --frames " + a + " " + b +
                             " --camera cylinder:360x48:60 --flow dis-medium --dt 0.05 --gyro ";
  const Result r = Run(common + "0,0,1 --out " + Out("derot"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Result r0 = Run(common + "0,0,0 --out " + Out("raw"));
  ASSERT_EQ(r0.exit_code, 0) << r0.err;
  for (const char* f : {"flow.png", "circle.png", "summary.json"}) {
    EXPECT_TRUE(fs::exists(dir_ / "derot" / f)) << f;
  }
  const Circle d = ReadCircle(dir_ / "derot" / "circle.csv");
  const Circle raw = ReadCircle(dir_ / "raw" / "circle.csv");
  ASSERT_EQ(d.flow.size(), 80u);
  EXPECT_GT(ValidFraction(d), kValidFractionBound);
  double sq = 0, raw_sq = 0;
  int n = 0;
  for (std::size_t i = 0; i < d.flow.size(); ++i) {
    if (!d.valid[i]) continue;
    ASSERT_TRUE(raw.valid[i]) << i;  // Derotation does not change validity.
    sq += d.flow[i] * d.flow[i];
    raw_sq += (raw.flow[i] + w) * (raw.flow[i] + w);
    ++n;
  }
  ASSERT_GT(n, 0);
  EXPECT_LT(std::sqrt(sq / n), kResidualBound_rad_per_s);
  EXPECT_LT(std::sqrt(raw_sq / n), kResidualBound_rad_per_s);
  const auto s = nlohmann::json::parse(Slurp(dir_ / "derot" / "summary.json"));
  for (const char* k : {"mu", "q", "E", "theta_r", "valid_fraction"}) EXPECT_TRUE(s.contains(k)) << k;
  EXPECT_EQ(s["preset"], "robust");  // --frames: camera flow, the robust preset by default
  // No translation: mu (a translational flow magnitude) is near zero.
  EXPECT_LT(std::abs(s["mu"].get<double>()), 0.1);
}

TEST_F(SenseRendered, BadInputNamesTheCulprit) {
  const auto [a, b] = RenderYawPair("cylinder:360x48:60", 0.0);
  auto expect_failure = [&](const std::string& args, const std::vector<std::string>& culprits) {
    const fs::path out = dir_ / "bad";
    const Result r = Run(args + " --out '" + out.string() + "'");
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
    for (const auto& c : culprits) EXPECT_THAT(r.err, HasSubstr(c)) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  expect_failure("sense --frames " + a + " " + b + " --camera cylinder:256x48:60 --gyro 0,0,0 --dt 0.05",
                 {a, "360x48", "256x48"});
  expect_failure("sense --frames " + a + " " + Out("nope.png") +
                     " --camera cylinder:360x48:60 --gyro 0,0,0 --dt 0.05",
                 {"nope.png"});
  expect_failure("sense --frames " + a + " " + b + " --camera cylinder:360x48:60 --dt 0.05", {"--gyro"});
  expect_failure("sense --frames " + a + " " + b + " --camera cylinder:360x48:60 --gyro 0,0,0 --dt -1",
                 {"--dt"});
  expect_failure("sense --sensor rendered --world corridor --pose 5,0.25,1,0 --velocity 1 --flow sobel",
                 {"sobel"});
  expect_failure("sense --sensor rendered --world corridor --pose 5,0.25,1,0 --velocity 1 --camera box:1",
                 {"box:1"});
}

}  // namespace
