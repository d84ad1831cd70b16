// The looming reflex against closed-form flows: a plane ahead, oblique planes and a
// wall alongside, with the flow phi(a) = v sin(a) / r(a) of each geometry.

#include "control/looming_reflex_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

namespace wallflow::control {
namespace {

constexpr double kV = 0.5;  // m/s

/// Translational flow of a surface whose range along bearing a is range(a)
/// (<= 0 or infinite: nothing there, the bearing is invalid).
CircleFlow FlowOf(const std::function<double(double)>& range, std::size_t n = 80) {
  CircleFlow f(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = f.grid.alpha_rad(i);
    const double r = range(a);
    f.valid[i] = r > 0.0 && std::isfinite(r);
    f.flow_rad_per_s[i] = f.valid[i] ? kV * std::sin(a) / r : 0.0;
  }
  return f;
}

/// A plane at distance D whose normal points at bearing beta: r = D / cos(a - beta).
CircleFlow Plane(double D, double beta = 0.0) {
  return FlowOf([=](double a) {
    const double c = std::cos(a - beta);
    return c > 1e-9 ? D / c : -1.0;
  });
}

TEST(LoomingReflex2D, APlaneAheadLoomsAtTheInverseTimeToContact) {
  for (double D : {0.3, 1.0, 4.0}) {
    const Looming2D l = MeasureLooming(Plane(D), {});
    ASSERT_TRUE(l.measured);
    EXPECT_NEAR(l.looming_per_s, kV / D, 1e-12 * kV / D) << D;
    EXPECT_NEAR(l.left_per_s, l.right_per_s, 1e-12) << D;
  }
}

TEST(LoomingReflex2D, AWallAlongsideLoomsAsTheTangentOfTheBearing) {
  // A wall on the left at d: r = d / sin(a) on the left half, nothing on the right.
  const double d = 1.0;
  const CircleFlow f = FlowOf([=](double a) { return std::sin(a) > 1e-9 ? d / std::sin(a) : -1.0; });
  const LoomingReflex2DParams p;
  std::vector<double> expected;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double a = WrapPi(f.grid.alpha_rad(i));
    if (a >= p.sector_min_deg * kPi / 180 && a <= p.sector_max_deg * kPi / 180) {
      expected.push_back(kV * std::tan(a) / d);
    }
  }
  ASSERT_EQ(expected.size() % 2, 1u) << "an odd count has one median";
  std::nth_element(expected.begin(), expected.begin() + expected.size() / 2, expected.end());
  const Looming2D l = MeasureLooming(f, p);
  ASSERT_TRUE(l.measured);
  EXPECT_NEAR(l.left_per_s, expected[expected.size() / 2], 1e-12);
  EXPECT_EQ(l.right_per_s, 0.0);
  // At the desired distance the wall alongside stays below the trigger mu_ref = v / d.
  const LoomingReflex2D reflex({.enabled = true});
  Command2D law;
  law.yaw_rate_rad_per_s = 0.1;
  const Command2D out = reflex.Apply(f, kV / d, 10.0, WallSide::kLeft, law);
  EXPECT_FALSE(out.reflex);
  EXPECT_EQ(out.yaw_rate_rad_per_s, 0.1);
}

TEST(LoomingReflex2D, TurnsAwayFromTheSideThatLoomsMore) {
  const double mu_ref = kV / 1.0;  // desired distance 1 m
  const LoomingReflex2D reflex({.enabled = true});
  Command2D law;
  law.yaw_rate_rad_per_s = 0.05;  // the law still turning gently left
  // A plane 0.5 m ahead, its normal 20 deg to the left: its left part is nearer.
  const Command2D right_turn = reflex.Apply(Plane(0.5, 0.35), mu_ref, 10.0, WallSide::kLeft, law);
  EXPECT_TRUE(right_turn.reflex);
  EXPECT_DOUBLE_EQ(right_turn.yaw_rate_rad_per_s, -3.0 * mu_ref);
  const Command2D left_turn = reflex.Apply(Plane(0.5, -0.35), mu_ref, 10.0, WallSide::kLeft, law);
  EXPECT_DOUBLE_EQ(left_turn.yaw_rate_rad_per_s, 3.0 * mu_ref);
  // Head-on, both sides alike: away from the followed wall's side.
  EXPECT_LT(reflex.Apply(Plane(0.5), mu_ref, 10.0, WallSide::kLeft, law).yaw_rate_rad_per_s, 0.0);
  EXPECT_GT(reflex.Apply(Plane(0.5), mu_ref, 10.0, WallSide::kRight, law).yaw_rate_rad_per_s, 0.0);
  // A law already turning away harder keeps its rate; the law's limit bounds the turn.
  law.yaw_rate_rad_per_s = -4.0;
  EXPECT_DOUBLE_EQ(reflex.Apply(Plane(0.5, 0.35), mu_ref, 10.0, WallSide::kLeft, law).yaw_rate_rad_per_s, -4.0);
  law.yaw_rate_rad_per_s = 0.0;
  EXPECT_DOUBLE_EQ(reflex.Apply(Plane(0.5, 0.35), mu_ref, 0.8, WallSide::kLeft, law).yaw_rate_rad_per_s, -0.8);
}

TEST(LoomingReflex2D, FarPlanesOffOrTooFewBearingsLeaveTheLaw) {
  Command2D law;
  law.yaw_rate_rad_per_s = 0.2;
  const double mu_ref = kV / 1.0;
  EXPECT_FALSE(LoomingReflex2D({.enabled = true}).Apply(Plane(1.5), mu_ref, 10, WallSide::kLeft, law).reflex);
  EXPECT_FALSE(LoomingReflex2D({}).Apply(Plane(0.3), mu_ref, 10, WallSide::kLeft, law).reflex);
  CircleFlow sparse = Plane(0.3);
  std::fill(sparse.valid.begin(), sparse.valid.end(), 0);
  sparse.valid[0] = sparse.valid[1] = 1;  // two bearings, fewer than min_valid_bearings
  EXPECT_FALSE(MeasureLooming(sparse, {}).measured);
  EXPECT_FALSE(LoomingReflex2D({.enabled = true}).Apply(sparse, mu_ref, 10, WallSide::kLeft, law).reflex);
}

TEST(LoomingReflex2D, BadParametersAreRefused) {
  EXPECT_THROW(LoomingReflex2D({.sector_min_deg = 30, .sector_max_deg = 10}), std::invalid_argument);
  EXPECT_THROW(LoomingReflex2D({.sector_max_deg = 95}), std::invalid_argument);
  EXPECT_THROW(LoomingReflex2D({.trigger_distance_ratio = 0}), std::invalid_argument);
  EXPECT_THROW(LoomingReflex2D({.yaw_rate_per_mu = -1}), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::control
