// The composed controller (control/wall_controller_2d.h): its presets on exact flow
// against the paper's law alone, and a flight past a stretch of wall with no flow at
// all against the exact-arc unicycle's truth.
#include "control/wall_controller_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "control/frames.h"
#include "control/single_wall.h"
#include "control/unicycle.h"

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;

WallLaw2DParams Law(double mu_ref_per_s) {
  WallLaw2DParams p;
  p.mu_ref_per_s = mu_ref_per_s;
  p.gain_k_s = 1.0;
  p.steering_gain = 2.0;
  return p;
}

// The flight of the tests: the wall y = 0 on the left of a vehicle at y = -d heading
// along +x (theta = yaw, d = -y, EQUATIONS.md (4)).
struct Truth {
  double theta_rad, d_m;
};
Truth TruthOf(const UnicycleState& s) { return {WrapTwoPi(s.yaw_rad), -s.p_W.y()}; }

class PresetOnExactFlow : public ::testing::TestWithParam<ControllerPreset> {};

TEST_P(PresetOnExactFlow, IsThePapersLaw) {
  // With every bearing measured exactly, nothing is missing: each preset's policy must
  // leave the paper's law unchanged (the far-wall test cannot fire: an exact mu obeys
  // the kinematic floor; the coverage is 1), step after step of a weaving flight, bit
  // for bit. The flight starts 0.6 m off the desired distance and turned 0.5 rad.
  const double v = 0.5, dt = 0.05, d_ref = 1.0;
  const WallLaw2D law(Law(v / d_ref));
  WallController2D wc(PresetParams(GetParam(), Law(v / d_ref)));
  const BearingGrid grid(80);
  const Unicycle uni(v);
  UnicycleState s;
  s.p_W = {0.0, -1.6};
  s.yaw_rad = 0.5;
  double last_rate = 0.0;
  for (int k = 0; k < 400; ++k) {
    const Truth t = TruthOf(s);
    const CircleFlow f = SingleWallCircleFlow(grid, t.theta_rad, v / t.d_m);
    const ControlStep2D step = wc.Step(f, last_rate, v, dt);
    const Command2D expected = law.Update(f);
    ASSERT_EQ(step.command.q, expected.q) << "step " << k;
    ASSERT_EQ(step.command.theta_ref_rad, expected.theta_ref_rad) << "step " << k;
    ASSERT_EQ(step.command.side, expected.side) << "step " << k;
    ASSERT_FALSE(step.command.held);
    ASSERT_FALSE(step.command.far_fit);
    last_rate = step.command.yaw_rate_rad_per_s;
    s = uni.Step(s, last_rate, dt);
  }
  EXPECT_NEAR(-s.p_W.y(), d_ref, 0.01) << "the law settles at the desired distance";
}

INSTANTIATE_TEST_SUITE_P(Presets, PresetOnExactFlow,
                         ::testing::Values(ControllerPreset::kPaper, ControllerPreset::kRobust),
                         [](const auto& param_info) {
                           return ControllerPresetName(param_info.param);
                         });

TEST(WallController2D, TheRobustPresetFliesABlindStretchOnItsBelief) {
  // Beside the wall at the desired distance, turned 0.3 rad toward it, the flow stops
  // for 4 s (no bearing measured: nothing is usable). The robust preset steers on its
  // belief, which the dead reckoning from the given yaw rate keeps equal to the truth
  // (the fits before were exact, the motion is the exact arc): belief heading and
  // distance within rounding of the truth, and the law on it turns the vehicle back
  // as it would with the data. The paper's preset flies straight on (q = 0) and closes
  // on the wall by v T sin(theta) in that time.
  const double v = 0.5, dt = 0.05, d_ref = 1.0;
  constexpr double kTol = 1e-9;  // rounding of 80 steps of dead reckoning
  const BearingGrid grid(80);
  const Unicycle uni(v);
  for (ControllerPreset preset : {ControllerPreset::kPaper, ControllerPreset::kRobust}) {
    WallController2D wc(PresetParams(preset, Law(v / d_ref)));
    UnicycleState s;
    s.p_W = {0.0, -d_ref};
    s.yaw_rad = 0.0;
    double rate = 0.0, min_d = 1e9;
    int held = 0;
    for (int k = 0; k < 200; ++k) {
      const Truth t = TruthOf(s);
      CircleFlow f = SingleWallCircleFlow(grid, t.theta_rad, v / t.d_m);
      const bool blind = k >= 20 && k < 100;
      if (blind) std::fill(f.valid.begin(), f.valid.end(), std::uint8_t{0});
      const ControlStep2D step = wc.Step(f, rate, v, dt);
      if (blind && preset == ControllerPreset::kRobust) {
        ASSERT_TRUE(step.command.held) << "step " << k;
        const Truth now = TruthOf(s);
        ASSERT_NEAR(std::remainder(step.belief.theta_rad - now.theta_rad, 2 * kPi), 0.0, kTol);
        ASSERT_NEAR(v / step.belief.mu_per_s, now.d_m, kTol) << "step " << k;
      }
      if (blind && preset == ControllerPreset::kPaper) {
        ASSERT_EQ(step.command.q, 0.0) << "step " << k;
      }
      held += step.command.held ? 1 : 0;
      rate = step.command.yaw_rate_rad_per_s;
      // A gust turns the vehicle 0.3 rad toward the wall just before the stretch; the
      // yaw rate the next step is given (the gyro's) includes it.
      if (k == 19) rate += 0.3 / dt;
      s = uni.Step(s, rate, dt);
      min_d = std::min(min_d, -s.p_W.y());
    }
    if (preset == ControllerPreset::kRobust) {
      EXPECT_EQ(held, 80);
      EXPECT_GT(min_d, 0.75) << "turned back from 0.3 rad on the belief";
    } else {
      EXPECT_EQ(held, 0);
      // Straight on at 0.3 rad for the 4 s: d falls by v T sin(0.3) = 0.59 m.
      EXPECT_NEAR(min_d, d_ref - v * 4.0 * std::sin(0.3), 0.06);
    }
  }
}

TEST(WallController2D, PresetNamesParseAndBadOnesAreRejected) {
  for (ControllerPreset p : {ControllerPreset::kPaper, ControllerPreset::kRobust}) {
    EXPECT_EQ(ParseControllerPreset(ControllerPresetName(p), "--preset"), p);
  }
  try {
    ParseControllerPreset("fast", "--preset");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--preset"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fast"), std::string::npos) << e.what();
  }
  WallController2DParams bad = PresetParams(ControllerPreset::kRobust);
  bad.policy.far_fit_ratio = -1.0;
  EXPECT_THROW(WallController2D{bad}, std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::control
