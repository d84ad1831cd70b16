// The missing-flow policy (control/missing_flow_policy_2d.h), alone and through the
// composed controller's Command, against the single-wall closed forms.
#include "tests/control/q_closed_form.h"
#include "control/missing_flow_policy_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "control/single_wall.h"
#include "control/wall_controller_2d.h"

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;

using testing::QClosedForm;

WallController2D Controller(const MissingFlowPolicy2DParams& policy, const WallLaw2DParams& law) {
  WallController2DParams p;
  p.law = law;
  p.policy = policy;
  return WallController2D(p);
}

// The flow of a wall of heading theta, mu, seen only within half_width of the heading
// and the tail (the Section 3 usable set: those arcs and their quarter-turn images).
CircleFlow NarrowFlow(const BearingGrid& grid, double theta, double mu, double half_width_rad) {
  CircleFlow f = SingleWallCircleFlow(grid, theta, mu);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (std::abs(std::sin(grid.alpha_rad(i))) > std::sin(half_width_rad)) f.valid[i] = 0;
  }
  return f;
}

TEST(MissingFlowPolicy2D, FarWallFitKeepsTheBelievedSideAndIsNotTaken) {
  // A wall on the right, parallel (theta = pi), measured at mu = 0.1 (5 m at v = 0.5)
  // where the kinematic floor says the nearest surface is within 1.05 m (floor 0.476):
  // 0.1 < 0.5 * 0.476, so the fit is of a farther wall and the side switch, which on
  // this flow alone picks the right (E_left - E_right = (3 pi / 2) > 0, the
  // SwitchingPicksTheSideOfTheWall closed form), keeps the believed left side.
  const BearingGrid grid(80);
  MissingFlowPolicy2DParams pp;
  pp.limit_mu_drop = true;
  pp.far_fit_ratio = 0.5;
  const MissingFlowPolicy2D policy(pp);
  WallLaw2DParams law;
  law.mu_ref_per_s = 0.5;
  const WallController2D wc = Controller(pp, law);
  const CircleFlow f = SingleWallCircleFlow(grid, kPi, 0.1);
  WallBelief2D b{true, 0.05, 0.5};
  b.mu_floor_per_s = 0.5 / 1.05;
  b.side = WallSide::kLeft;
  const SingleWallFit fit = FitSingleWall(grid, policy.Kappa(f, b));
  EXPECT_TRUE(policy.IsFarFit(fit, b));
  EXPECT_EQ(policy.MeasuredSide(WallSide::kAuto, fit, true, b), WallSide::kLeft);
  const Command2D c = wc.Command(f, b);
  EXPECT_TRUE(c.far_fit);
  EXPECT_FALSE(c.held);
  EXPECT_EQ(c.side, WallSide::kLeft);
  EXPECT_TRUE(c.flow_available);
  EXPECT_FALSE(WallController2D::TakesFit(c)) << "the wall followed went unmeasured";
  // Without a believed side, or with the fit consistent with the floor (mu = 0.3 >
  // 0.5 * 0.476), the switch is free and picks the right.
  WallBelief2D no_side = b;
  no_side.side = WallSide::kAuto;
  EXPECT_EQ(wc.Command(f, no_side).side, WallSide::kRight);
  const Command2D near = wc.Command(SingleWallCircleFlow(grid, kPi, 0.3), b);
  EXPECT_FALSE(near.far_fit);
  EXPECT_EQ(near.side, WallSide::kRight);
  EXPECT_TRUE(WallController2D::TakesFit(near));
  // Off (ratio 0), or without a valid belief: the paper's switch.
  EXPECT_EQ(Controller(MissingFlowPolicy2DParams{}, law).Command(f, b).side, WallSide::kRight);
  EXPECT_FALSE(policy.IsFarFit(fit, WallBelief2D{}));
}

TEST(MissingFlowPolicy2D, LowCoverageKeepsTheBelievedSide) {
  // The right-hand wall seen only within 50 deg of the heading and the tail: the fit's
  // coverage, the least eigenvalue of the sin^4 / sin^2 cos^2 Gram matrix on those arcs
  // over pi/4, is 0.34, against 1 on the full circle. Below side_hold_coverage = 0.5 the
  // believed left side is kept; with full data the switch picks the right.
  const BearingGrid grid(80);
  MissingFlowPolicy2DParams pp;
  pp.side_hold_coverage = 0.5;
  WallLaw2DParams law;
  law.distance_control = false;
  const WallController2D wc = Controller(pp, law);
  const CircleFlow f = NarrowFlow(grid, kPi - 0.1, 0.5, 50 * kPi / 180);
  WallBelief2D b{true, 0.1, 0.5};
  b.side = WallSide::kLeft;
  const Command2D free = WallLaw2D(law).Update(f);
  ASSERT_TRUE(free.flow_available);
  ASSERT_EQ(free.side, WallSide::kRight) << "the unconstrained switch on the thin data";
  const Command2D c = wc.Command(f, b);
  ASSERT_LT(c.fit.coverage, 0.5);
  EXPECT_EQ(c.side, WallSide::kLeft);
  EXPECT_DOUBLE_EQ(c.theta_ref_rad, 0.0);
  EXPECT_EQ(wc.Command(SingleWallCircleFlow(grid, kPi - 0.1, 0.5), b).side, WallSide::kRight);
  // A side the user fixed is never overridden.
  law.side = WallSide::kRight;
  EXPECT_EQ(Controller(pp, law).Command(f, b).side, WallSide::kRight);
}

// A straight corridor along the heading: the left wall at v / mu_left, the right one
// at v / mu_right, each bearing seeing the wall on its side.
CircleFlow CorridorFlow(const BearingGrid& grid, double mu_left, double mu_right) {
  const CircleFlow left = SingleWallCircleFlow(grid, 0.0, mu_left);
  CircleFlow f = SingleWallCircleFlow(grid, kPi, mu_right);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (std::sin(grid.alpha_rad(i)) > 0.0) {
      f.flow_rad_per_s[i] = left.flow_rad_per_s[i];
      f.valid[i] = left.valid[i];
    }
  }
  return f;
}

TEST(MissingFlowPolicy2D, SideSwitchNeedsTheOtherSideClearlyCheaper) {
  // The right wall 10 % nearer than the left: the free Section 4 switch takes the
  // right, by a cost ratio E_right / E_left = rho < 1. With the belief on the left, a
  // side_switch_ratio above rho still switches, one below keeps the left and steers
  // exactly as the law fixed to the left would. The right wall three times nearer
  // is cheaper by far more, and switches at a ratio of 0.5 too.
  const BearingGrid grid(80);
  WallLaw2DParams law;
  law.distance_control = false;
  const CircleFlow f = CorridorFlow(grid, 0.5, 0.55);
  const Command2D free = WallLaw2D(law).Update(f);
  ASSERT_TRUE(free.flow_available);
  ASSERT_EQ(free.side, WallSide::kRight);
  const double rho = free.cost_right / free.cost_left;
  ASSERT_GT(rho, 0.0);
  ASSERT_LT(rho, 1.0);
  WallBelief2D b{true, 0.0, 0.5};
  b.side = WallSide::kLeft;
  const auto command = [&](double ratio, const CircleFlow& flow) {
    MissingFlowPolicy2DParams pp;
    pp.side_switch_ratio = ratio;
    return Controller(pp, law).Command(flow, b);
  };
  EXPECT_EQ(command(1.0, f).side, WallSide::kRight);
  EXPECT_EQ(command(std::min(1.0, 1.01 * rho), f).side, WallSide::kRight);
  const Command2D kept = command(0.99 * rho, f);
  EXPECT_EQ(kept.side, WallSide::kLeft);
  const Command2D fixed_left =
      WallLaw2D(law).Steer(grid, Kappa(f, AntipodePolicy::kRequireBoth), kept.fit, WallSide::kLeft);
  EXPECT_EQ(kept.q, fixed_left.q);
  EXPECT_EQ(kept.theta_ref_rad, 0.0);
  EXPECT_EQ(kept.cost_left, free.cost_left);  // Both costs as evaluated, for the log.
  EXPECT_EQ(kept.cost_right, free.cost_right);
  EXPECT_EQ(command(0.5, CorridorFlow(grid, 0.5, 1.5)).side, WallSide::kRight);
  // Without a believed side there is nothing to hold.
  b.side = WallSide::kAuto;
  EXPECT_EQ(command(0.99 * rho, f).side, WallSide::kRight);
}

TEST(MissingFlowPolicy2D, NoDataSteersOnTheBelievedWallsClosedForm) {
  // Nothing measured; the belief: the left wall at d = 1 m (mu_b = 0.5 = mu_r, so
  // theta_r = 0) approached at theta_b = 0.6 rad. The command is eq (7) on the believed
  // wall's flow, i.e. the closed form q(0.6; 0) = (pi/4)(sin 1.2 - 3 sin 0.6) < 0: a
  // right turn, away from the wall. With kStraight, or without a belief: q = 0.
  constexpr double kTol = 1e-12;  // the 80-point rule integrates eq (7) exactly here
  MissingFlowPolicy2DParams pp;
  pp.no_data = NoDataAction::kBelievedWall;
  WallLaw2DParams law;
  law.derivative_form = DerivativeForm::kPaperTan;
  law.mu_ref_per_s = 0.5;
  CircleFlow none(80);
  std::fill(none.valid.begin(), none.valid.end(), std::uint8_t{0});
  WallBelief2D b{true, 0.6, 0.5};
  b.side = WallSide::kLeft;
  const Command2D c = Controller(pp, law).Command(none, b);
  ASSERT_TRUE(c.held);
  ASSERT_TRUE(c.flow_available);
  EXPECT_FALSE(WallController2D::TakesFit(c));
  EXPECT_EQ(c.usable_fraction, 0.0) << "of the measured flow";
  EXPECT_EQ(c.side, WallSide::kLeft);
  EXPECT_NEAR(c.theta_ref_rad, 0.0, kTol);
  EXPECT_NEAR(c.q, QClosedForm(0.6, 0.0), kTol);
  EXPECT_LT(c.yaw_rate_rad_per_s, 0.0);
  EXPECT_FALSE(Controller(pp, law).Command(none, WallBelief2D{}).flow_available);
  pp.no_data = NoDataAction::kStraight;
  const Command2D off = Controller(pp, law).Command(none, b);
  EXPECT_FALSE(off.flow_available);
  EXPECT_FALSE(off.held);
  EXPECT_EQ(off.q, 0.0);
}

TEST(MissingFlowPolicy2D, TheFloorAndTheBelievedArcApplyOnlyWhenSwitchedOn) {
  // The floor enters the law only with limit_mu_drop (and the normalisation only with
  // it); kappa's believed-wall pairs use the belief's heading only when it is valid
  // (Kappa's believed-wall form, tested against the corridor closed form in
  // wall_law_2d_test.cpp).
  WallBelief2D b{true, 0.3, 0.5};
  b.mu_floor_per_s = 0.4;
  MissingFlowPolicy2DParams pp;
  pp.lambda_on_regulated_mu = true;
  EXPECT_EQ(MissingFlowPolicy2D(pp).Modifiers(b).mu_floor_per_s, 0.0);
  EXPECT_FALSE(MissingFlowPolicy2D(pp).Modifiers(b).lambda_on_regulated_mu);
  pp.limit_mu_drop = true;
  EXPECT_EQ(MissingFlowPolicy2D(pp).Modifiers(b).mu_floor_per_s, 0.4);
  EXPECT_TRUE(MissingFlowPolicy2D(pp).Modifiers(b).lambda_on_regulated_mu);
  const BearingGrid grid(80);
  CircleFlow f = SingleWallCircleFlow(grid, 0.3, 0.5);
  f.valid[3] = 0;
  pp.antipode_policy = AntipodePolicy::kBelievedWall;
  const MissingFlowPolicy2D policy(pp);
  const ExtendedFlow with = policy.Kappa(f, b);
  const ExtendedFlow expected = Kappa(f, AntipodePolicy::kBelievedWall, 0.3);
  EXPECT_EQ(with.kappa, expected.kappa);
  EXPECT_EQ(with.valid, expected.valid);
  const ExtendedFlow without = policy.Kappa(f, WallBelief2D{});
  EXPECT_EQ(without.valid, Kappa(f, AntipodePolicy::kOneSided).valid);
}

TEST(MissingFlowPolicy2D, BadParametersThrowNamingThem) {
  for (const char* name : {"far_fit_ratio", "side_hold_coverage"}) {
    MissingFlowPolicy2DParams p;
    (std::string(name) == "far_fit_ratio" ? p.far_fit_ratio : p.side_hold_coverage) = 1.5;
    try {
      MissingFlowPolicy2D policy(p);
      ADD_FAILURE() << "no throw for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  for (const double ratio : {0.0, -0.5, 1.5}) {
    MissingFlowPolicy2DParams p;
    p.side_switch_ratio = ratio;
    EXPECT_THROW(MissingFlowPolicy2D{p}, std::invalid_argument) << ratio;
  }
}

}  // namespace
}  // namespace wallflow::control
