// The ideal sensor against the closed form of a single infinite wall:
// flow = (v/d) sin(a) sin(a + theta) on the rays that hit it, zero (valid)
// on the rays that escape, invalid on textureless material.
#include "render/ideal_sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "apps/run/sense_run.h"
#include "control/frames.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

// Ranges come back as floats from Embree: relative error a few float ulps
// (~1e-7) of the range, so the flow v sin(a)/r carries the same relative
// error; 2e-6 of the largest flow (v/d) leaves margin for the ray-triangle
// arithmetic in single precision.
constexpr double kRelTol = 2e-6;

Eigen::Matrix3d Yaw(double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

/// A vertical quad wall along the x axis at y = y_wall, x in [-L, L], z in [0, H].
worlds::World WallWorld(double y_wall, double half_length, bool textureless) {
  worlds::World w;
  w.name = "test_wall";
  render::Mesh m;
  m.name = "wall";
  const float y = static_cast<float>(y_wall), l = static_cast<float>(half_length);
  m.positions_W = {{-l, y, 0}, {l, y, 0}, {l, y, 3}, {-l, y, 3}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.material = 0;
  w.meshes.push_back(m);
  render::Material mat;
  mat.name = textureless ? "flat" : "textured";
  mat.textureless = textureless;
  w.materials.push_back(mat);
  return w;
}

TEST(IdealSensor, LongWallMatchesClosedFormAtEveryBearing) {
  // long_wall: a wall on y = 0 from x = -100 to 100 m (docs/worlds.md). From
  // (x0, -d) at heading theta the ray at bearing a meets y = 0 where
  // sin(a + theta) > 0, at x = x0 + d cot(a + theta); beyond the wall's ends
  // it escapes (flow 0).
  const worlds::World world = worlds::MakeBuiltinWorld("long_wall");
  const render::Scene scene(world.meshes, world.materials);
  const render::IdealSensor2D sensor(scene, render::IdealSensorParams{80, 0.0, 0.0});
  std::mt19937_64 rng(1);
  for (double d : {0.5, 1.0, 3.0}) {
    for (double theta : {0.0, 0.3, 1.2, -0.7, 2.5}) {
      for (double v : {0.5, 2.0}) {
        const double x0 = -20.0;
        const auto m = sensor.Measure(Yaw(theta), {x0, -d, 1.0}, {v, 0, 0}, rng);
        for (std::size_t i = 0; i < m.flow.size(); ++i) {
          const double a = m.flow.grid.alpha_rad(i);
          const double s = std::sin(a + theta);
          double expected = 0.0;
          if (s > 0) {
            const double x_hit = x0 + d * std::cos(a + theta) / s;
            if (std::abs(x_hit) < 100.0) expected = (v / d) * std::sin(a) * s;
            if (std::abs(std::abs(x_hit) - 100.0) < 1e-3) continue;  // Grazing the end.
          }
          EXPECT_TRUE(m.flow.valid[i]);
          EXPECT_NEAR(m.flow.flow_rad_per_s[i], expected, kRelTol * v / d + 1e-12)
              << "d=" << d << " theta=" << theta << " v=" << v << " alpha=" << a;
        }
      }
    }
  }
}

TEST(IdealSensor, TexturelessInvalidEscapedValidZero) {
  const worlds::World world = WallWorld(1.0, 50.0, true);
  const render::Scene scene(world.meshes, world.materials);
  const render::IdealSensor2D sensor(scene, render::IdealSensorParams{40, 0.0, 0.0});
  std::mt19937_64 rng(1);
  const auto m = sensor.Measure(Yaw(0.0), {0, 0, 1}, {1, 0, 0}, rng);
  for (std::size_t i = 0; i < m.flow.size(); ++i) {
    const double a = m.flow.grid.alpha_rad(i);
    // Rays towards +y (sin a > 0) hit the textureless wall unless they pass its ends.
    const bool hits = std::sin(a) > 0 && std::abs(std::cos(a) / std::sin(a)) < 50.0;
    EXPECT_EQ(m.flow.valid[i], hits ? 0 : 1) << "alpha=" << a;
    if (!hits) {
      EXPECT_EQ(m.flow.flow_rad_per_s[i], 0.0) << "escaped ray, alpha=" << a;
    }
  }
}

TEST(IdealSensor, RelativeNoiseHasRequestedSigma) {
  // With noise_rel = f, sigma = f * mean|flow| of each measurement; the sample
  // standard deviation of (noisy - exact) over 200 measurements x 80 bearings
  // (16000 draws) is within 3 % of sigma (standard error 1/sqrt(2*16000) = 0.6 %).
  const worlds::World world = WallWorld(1.0, 1e4, false);
  const render::Scene scene(world.meshes, world.materials);
  const render::IdealSensor2D exact(scene, render::IdealSensorParams{80, 0.0, 0.0});
  const render::IdealSensor2D noisy(scene, render::IdealSensorParams{80, 0.0, 0.116});
  std::mt19937_64 rng(42);
  const auto m0 = exact.Measure(Yaw(0.0), {0, 0, 1}, {1, 0, 0}, rng);
  double mean_abs = 0;
  for (double f : m0.flow.flow_rad_per_s) mean_abs += std::abs(f);
  mean_abs /= 80.0;
  double sum_sq = 0;
  int n = 0;
  for (int k = 0; k < 200; ++k) {
    const auto m = noisy.Measure(Yaw(0.0), {0, 0, 1}, {1, 0, 0}, rng);
    EXPECT_NEAR(m.noise_sigma_rad_per_s, 0.116 * mean_abs, 1e-9);
    for (std::size_t i = 0; i < 80; ++i) {
      const double e = m.flow.flow_rad_per_s[i] - m0.flow.flow_rad_per_s[i];
      sum_sq += e * e;
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.116 * mean_abs, 0.03 * 0.116 * mean_abs);
}

TEST(IdealSensor, RaysFollowTheBodyAttitude) {
  // Rolled by 90 deg about x_B, the body's horizontal ring of rays lies in the
  // world's x-z plane, ray_W = (cos a, 0, sin a): none reaches the wall at y = 1 m,
  // so every sample is an escaped ray, valid with zero flow.
  const worlds::World world = WallWorld(1.0, 1e4, false);
  const render::Scene scene(world.meshes, world.materials);
  const render::IdealSensor2D sensor(scene, render::IdealSensorParams{8, 0.0, 0.0});
  std::mt19937_64 rng(1);
  const auto m =
      sensor.Measure(RotationFromYawPitchRoll(0.0, 0.0, kPi / 2), {0, 0, 1}, {1, 0, 0}, rng);
  for (std::size_t i = 0; i < m.flow.size(); ++i) {
    const double a = m.flow.grid.alpha_rad(i);
    // Ray_W = R_x(90deg) (cos a, sin a, 0) = (cos a, 0, sin a): never reaches y = 1.
    EXPECT_FALSE(std::isfinite(m.ranges_m[i])) << a;
    EXPECT_EQ(m.flow.flow_rad_per_s[i], 0.0);
  }
}

TEST(IdealSensor, RejectsBadParams) {
  const worlds::World world = WallWorld(1.0, 10.0, false);
  const render::Scene scene(world.meshes, world.materials);
  EXPECT_THROW(render::IdealSensor2D(scene, render::IdealSensorParams{10, 0, 0}), std::invalid_argument);
  EXPECT_THROW(render::IdealSensor2D(scene, render::IdealSensorParams{80, -1, 0}), std::invalid_argument);
  EXPECT_THROW(render::IdealSensor2D(scene, render::IdealSensorParams{80, 0, NAN}), std::invalid_argument);
  EXPECT_THROW(render::IdealSensor2D(scene, render::IdealSensorParams{80, 0.1, 0.1}), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::loop
