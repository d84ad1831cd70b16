// The rendered sensor end to end in built-in worlds: render two frames,
// estimate, derotate, resample, and compare with the ideal sensor (exact
// ray-cast flow, vision/motion_field.h) at the same pose and velocity.
#include "apps/sim/rendered_sensor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "render/ideal_sensor.h"
#include "tests/apps/circle_compare.h"
#include "control/single_wall.h"
#include "control/wall_law_2d.h"
#include "render/renderer.h"
#include "worlds/world.h"

namespace wallflow::loop {
namespace {

using rendered_test::Scenario;

using rendered_test::CompareCircleFlow;

// Corridor, 1 m from the left wall, 1 m/s, 20 Hz, DIS medium at 512x256
// equirect: the target is RMS error under 10 % of the mean |flow|,
// with and without a yaw rate (derotation on). The ideal reference is the
// instantaneous flow at the first pose; the finite 0.05 s step alone differs
// from it by a few percent (mu dt = 0.05 near the wall), part of the budget.
TEST(RenderedSensor2D, CorridorCircleFlowMatchesIdealWithinTenPercent) {
  Scenario s("corridor");
  const Eigen::Isometry3d X_WB0 = render::BodyPose(s.world.start.p_WB, s.world.start.yaw_rad);
  const Eigen::Vector3d v(1.0, 0.0, 0.0);
  constexpr double kDt_s = 0.05;
  RenderedSensorParams p;
  p.camera = "equirect:512x256";
  p.flow_method = "dis-medium";
  RenderedSensor2D sensor(s.scene, p);
  render::IdealSensor2D ideal(s.scene, {80, 0.0, 0.0});
  std::mt19937_64 rng(1);
  const control::CircleFlow truth = ideal.Measure(X_WB0.linear(), X_WB0.translation(), v, rng).flow;
  for (double yaw_rate : {0.0, 0.5}) {
    const Eigen::Vector3d w(0.0, 0.0, yaw_rate);
    const auto m = sensor.Measure(X_WB0, RenderedSensor2D::MovedPose(X_WB0, v, w, kDt_s), w, kDt_s);
    const rendered_test::CircleComparison c = CompareCircleFlow(m.flow, truth);
    std::printf("corridor 512x256 dis-medium yaw %.1f rad/s: rms %.1f %% of mean |flow|, %.0f %% valid\n",
                yaw_rate, 100 * c.rms_rel, 100 * c.valid_fraction);
    EXPECT_LT(c.rms_rel, 0.10) << "yaw rate " << yaw_rate;
    EXPECT_GT(c.valid_fraction, 0.9) << "yaw rate " << yaw_rate;
  }
}

// The single wall under an empty sky (long_wall): the sky is textureless, so
// of every antipodal pair only the wall member is measured. With the rendered
// sensor's policy (kOneSided) kappa exists on the whole circle and mu = v/d
// comes out right; the literal kRequireBoth leaves nothing (the Section 3
// scenario would be blind). The escaping member's true flow is zero, so the
// one-sided kappa is the paper's.
TEST(RenderedSensor2D, SingleWallUnderSkyNeedsOneSidedKappa) {
  Scenario s("long_wall");
  const Eigen::Isometry3d X_WB0 = render::BodyPose(s.world.start.p_WB, s.world.start.yaw_rad);
  const Eigen::Vector3d v(1.0, 0.0, 0.0);
  RenderedSensorParams p;
  p.camera = "equirect:512x256";
  p.flow_method = "dis-medium";
  RenderedSensor2D sensor(s.scene, p);
  const auto m = sensor.Measure(X_WB0, RenderedSensor2D::MovedPose(X_WB0, v, Eigen::Vector3d::Zero(), 0.05),
                                Eigen::Vector3d::Zero(), 0.05);
  // The sky half is invalid, the wall half valid.
  std::size_t wall_valid = 0, sky_valid = 0;
  for (std::size_t i = 0; i < m.flow.size(); ++i) {
    (m.flow.grid.alpha_rad(i) < kPi ? wall_valid : sky_valid) += m.flow.valid[i];
  }
  EXPECT_GT(wall_valid, 0.8 * m.flow.size() / 2);
  EXPECT_EQ(sky_valid, 0u);
  const auto both = control::Kappa(m.flow, control::AntipodePolicy::kRequireBoth);
  std::size_t n_both = 0;
  for (auto ok : both.valid) n_both += ok;
  EXPECT_EQ(n_both, 0u) << "kRequireBoth discards every pair of the single wall";
  const auto one = control::Kappa(m.flow, kRenderedSensorAntipodePolicy);
  std::size_t n_one = 0;
  for (auto ok : one.valid) n_one += ok;
  EXPECT_GT(n_one, 0.8 * m.flow.size());
  // The wall is 1 m away: mu = v/d = 1 /s; the harmonic fit over the one-sided
  // kappa recovers it to the flow's accuracy (10 %).
  const double mu = control::EstimateMu(m.flow.grid, one, control::MuEstimator::kHarmonicFit);
  EXPECT_NEAR(mu, 1.0, 0.1);
}

// The closed-loop interface: the first step only renders; later steps give the
// flow from the previous frame. Same inputs, same bits.
TEST(RenderedSensor2D, StepIsDeterministic) {
  Scenario s("corner_room");
  const Eigen::Isometry3d X0 = render::BodyPose(s.world.start.p_WB, s.world.start.yaw_rad);
  const Eigen::Vector3d v(1.0, 0.0, 0.0), w(0.0, 0.0, 0.3);
  std::vector<double> runs[2];
  for (auto& out : runs) {
    RenderedSensorParams p;
    p.image_noise_grey_levels = 2.0;
    p.gyro_noise_rad_per_s = 0.01;
    RenderedSensor2D sensor(s.scene, p);
    Eigen::Isometry3d X = X0;
    EXPECT_FALSE(sensor.Step(X, w, 0.05).has_value());
    for (int k = 0; k < 3; ++k) {
      X = RenderedSensor2D::MovedPose(X, v, w, 0.05);
      const auto m = sensor.Step(X, w, 0.05);
      ASSERT_TRUE(m.has_value());
      out.insert(out.end(), m->flow.flow_rad_per_s.begin(), m->flow.flow_rad_per_s.end());
    }
  }
  EXPECT_EQ(runs[0], runs[1]);
}

}  // namespace
}  // namespace wallflow::loop
