// The missing-flow policy (control/missing_flow_policy_2d.h), alone and through the
// composed controller's Command, against the single-wall closed forms.
#include "tests/control/q_closed_form.h"
#include "control/missing_flow_policy_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>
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
  for (const double width : {-1.0, 180.0, 400.0}) {
    MissingFlowPolicy2DParams p;
    p.gap_fill_max_deg = width;
    EXPECT_THROW(MissingFlowPolicy2D{p}, std::invalid_argument) << width;
  }
  MissingFlowPolicy2DParams p;
  p.gap_fill_edge_deg = 0.0;
  EXPECT_THROW(MissingFlowPolicy2D{p}, std::invalid_argument);
  p = {};
  p.gap_fill_max_gain = -1.0;
  EXPECT_THROW(MissingFlowPolicy2D{p}, std::invalid_argument);
  for (const double skip : {-4.5, std::numeric_limits<double>::quiet_NaN()}) {
    p = {};
    p.gap_fill_skip_deg = skip;
    EXPECT_THROW(MissingFlowPolicy2D{p}, std::invalid_argument) << skip;
  }
}

// What the controller steers on: the filled flow, or `flow` itself when nothing was filled.
CircleFlow Filled(const MissingFlowPolicy2D& policy, const CircleFlow& flow) {
  return policy.FillGaps(flow).value_or(flow);
}

// Translational flow at the bearings of `grid` for a vehicle at the origin moving at
// v along +x inside the axis-aligned box x in [x0, x1], y in [y0, y1] (x0 < 0 < x1,
// y0 < 0 < y1): v sin a / range, the range cast to the nearest box wall.
CircleFlow BoxFlow(const BearingGrid& grid, double v, double x0, double x1, double y0,
                   double y1) {
  CircleFlow f(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double a = grid.alpha_rad(i), c = std::cos(a), s = std::sin(a);
    double r = std::numeric_limits<double>::infinity();
    if (c > 0) r = std::min(r, x1 / c);
    if (c < 0) r = std::min(r, x0 / c);
    if (s > 0) r = std::min(r, y1 / s);
    if (s < 0) r = std::min(r, y0 / s);
    f.flow_rad_per_s[i] = v * s / r;
  }
  return f;
}

TEST(MissingFlowPolicy2D, GapFillingRestoresThePlaneThroughTheGapsEdges) {
  // One wall at every heading and distance, a run of 5-33 bearings (22.5-148.5 deg)
  // unmeasured where the wall is seen: the plane fitted to the edges is the wall, so
  // the filled flow is SingleWallFlow to rounding, with no knowledge of v.
  const BearingGrid grid(80);
  MissingFlowPolicy2DParams pp;
  pp.gap_fill_max_deg = 170.0;
  const MissingFlowPolicy2D policy(pp);
  int filled_runs = 0;
  for (const double theta : {0.0, 0.4, 1.2, 2.5, kPi, 3.6, 5.9}) {
    for (const double mu : {0.1, 0.5, 2.0}) {
      for (const std::size_t len : {5u, 12u, 33u}) {
        for (std::size_t begin = 0; begin < grid.size(); begin += 7) {
          CircleFlow f = SingleWallCircleFlow(grid, theta, mu);
          // Only runs whose bearings and edge samples all see the wall.
          bool sees = true;
          for (std::size_t j = 0; j < len + 8; ++j) {
            const double a = grid.alpha_rad((begin + grid.size() - 4 + j) % grid.size());
            sees = sees && std::sin(a + theta) > 0.05;
          }
          if (!sees) continue;
          for (std::size_t j = 0; j < len; ++j) f.valid[(begin + j) % grid.size()] = 0;
          const CircleFlow g = Filled(policy, f);
          ++filled_runs;
          for (std::size_t i = 0; i < grid.size(); ++i) {
            ASSERT_EQ(g.valid[i], 1) << theta << " " << mu << " " << begin << " " << i;
            EXPECT_NEAR(g.flow_rad_per_s[i], SingleWallFlow(grid.alpha_rad(i), theta, mu),
                        1e-12 * mu);
          }
        }
      }
    }
  }
  EXPECT_GT(filled_runs, 100);
}

TEST(MissingFlowPolicy2D, GapFillSkipPassesOverTheSamplesNextToTheGap) {
  // A camera's flow at a gap's boundary comes from a matching window reaching across
  // the edge into the gap: here the sample either side of a 12-bearing gap in one wall
  // carries 0.3 of the wall's flow (a farther surface's). With gap_fill_skip_deg of
  // one bearing (4.5 deg) the plane is fitted to the two samples beyond it on each
  // side and is the wall again; without, the fill is off by more than a tenth. A side
  // with fewer than skip + edge measured samples gives its samples from the gap on:
  // then skip changes nothing.
  const BearingGrid grid(80);
  const double theta = 0.4, mu = 1.5;
  const std::size_t begin = 14, len = 12;
  CircleFlow f = SingleWallCircleFlow(grid, theta, mu);
  for (std::size_t j = 0; j < len; ++j) f.valid[begin + j] = 0;
  for (const std::size_t s : {begin - 1, begin + len}) f.flow_rad_per_s[s] *= 0.3;
  MissingFlowPolicy2DParams pp;
  pp.gap_fill_max_deg = 170.0;
  const CircleFlow without = Filled(MissingFlowPolicy2D(pp), f);
  pp.gap_fill_skip_deg = 4.5;
  const CircleFlow with = Filled(MissingFlowPolicy2D(pp), f);
  double worst_without = 0.0;
  for (std::size_t j = 0; j < len; ++j) {
    const std::size_t i = begin + j;
    const double truth = SingleWallFlow(grid.alpha_rad(i), theta, mu);
    ASSERT_EQ(with.valid[i], 1) << i;
    EXPECT_NEAR(with.flow_rad_per_s[i], truth, 1e-12 * mu) << i;
    if (without.valid[i]) {
      worst_without = std::max(worst_without, std::abs(without.flow_rad_per_s[i] - truth));
    }
  }
  EXPECT_GT(worst_without, 0.1 * mu);
  // One side short: only two measured samples after the gap (then another gap). The
  // long side before it still passes over its corrupted boundary sample.
  CircleFlow g = SingleWallCircleFlow(grid, theta, mu);
  for (std::size_t j = 0; j < len; ++j) g.valid[begin + j] = 0;
  g.valid[begin + len + 2] = 0;
  g.flow_rad_per_s[begin - 1] *= 0.3;
  const CircleFlow short_with = Filled(MissingFlowPolicy2D(pp), g);
  pp.gap_fill_skip_deg = 0.0;
  const CircleFlow short_without = Filled(MissingFlowPolicy2D(pp), g);
  for (std::size_t j = 0; j < len; ++j) {
    const std::size_t i = begin + j;
    ASSERT_EQ(short_with.valid[i], 1) << i;
    EXPECT_NE(short_with.flow_rad_per_s[i], short_without.flow_rad_per_s[i])
        << "the long side skips";
  }
  // With both sides short the gap's fill is the same bit for bit (the one-bearing
  // gaps that shorten them have long far sides of their own).
  g.valid[begin - 3] = 0;
  pp.gap_fill_skip_deg = 4.5;
  const CircleFlow both_short_with = Filled(MissingFlowPolicy2D(pp), g);
  pp.gap_fill_skip_deg = 0.0;
  const CircleFlow both_short_without = Filled(MissingFlowPolicy2D(pp), g);
  for (std::size_t j = 0; j < len; ++j) {
    EXPECT_EQ(both_short_with.flow_rad_per_s[begin + j],
              both_short_without.flow_rad_per_s[begin + j]) << begin + j;
  }
}

TEST(MissingFlowPolicy2D, ATexturelessStretchOfTheWallAheadIsRestoredAndCommandedOn) {
  // A box room, the vehicle 1 m from the left wall heading at the wall 2 m ahead, whose
  // stretch y in [-1.2, 0.55] is textureless (the ten bearings from -29.25 to 11.25 deg unmeasured). Both
  // edges of that run lie on the wall ahead for two samples (9 deg), so the fill is
  // the wall's ray-cast flow and the composed controller commands what it commands
  // with every bearing measured; without the fill the wall ahead is not seen.
  const BearingGrid grid(80);
  const double v = 0.5;
  const CircleFlow truth = BoxFlow(grid, v, -4.0, 2.0, -3.0, 1.0);
  CircleFlow f = truth;
  std::size_t unmeasured = 0;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double a = grid.alpha_rad(i), y = 2.0 * std::tan(a);
    if (std::cos(a) > 0 && y > -1.2 && y < 0.55) {
      f.valid[i] = 0;
      ++unmeasured;
    }
  }
  ASSERT_EQ(unmeasured, 10u);
  WallController2DParams p = PresetParams(ControllerPreset::kRobust, WallLaw2DParams{});
  p.law.mu_ref_per_s = v / 1.0;
  p.policy.gap_fill_max_deg = 170.0;
  p.policy.gap_fill_edge_deg = 9.0;
  const MissingFlowPolicy2D policy(p.policy);
  const CircleFlow g = Filled(policy, f);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    ASSERT_EQ(g.valid[i], 1) << i;
    EXPECT_NEAR(g.flow_rad_per_s[i], truth.flow_rad_per_s[i], 1e-12) << i;
  }
  const WallController2D with(p);
  const Command2D filled = with.Command(f, WallBelief2D{});
  const Command2D measured = with.Command(truth, WallBelief2D{});
  EXPECT_NEAR(filled.yaw_rate_rad_per_s, measured.yaw_rate_rad_per_s, 1e-9);
  EXPECT_NEAR(filled.mu_per_s, measured.mu_per_s, 1e-9);
  p.policy.gap_fill_max_deg = 0.0;
  const Command2D unfilled = WallController2D(p).Command(f, WallBelief2D{});
  // Without the fill the fit misses most of the approach to the wall ahead (0.03 rad
  // against 0.12) and the command turns towards the side wall (0.096 rad/s against 0.024).
  EXPECT_LT(unfilled.fit.theta_rad, 0.5 * measured.fit.theta_rad);
  EXPECT_GT(unfilled.yaw_rate_rad_per_s - measured.yaw_rate_rad_per_s, 0.05);
}

TEST(MissingFlowPolicy2D, TheGainBoundKeepsTheMiddleOfAGapWhoseEdgesAreGrazing) {
  // The wall on the left at 1 m, parallel, unmeasured from 24.75 to 155.25 deg: the
  // edges' flow is at grazing bearings and says little of the wall's distance. The
  // plane's flow at bearing a has noise gain sqrt(b^T G^-1 b) in units of one
  // sample's: 1.09 next to an edge, 2.1 at 38 deg, 5.0 in the middle. With a bound of
  // 2 the bearings near the edges are filled (exactly) and the middle stays
  // unmeasured; with none the whole run is filled.
  const BearingGrid grid(80);
  CircleFlow f = SingleWallCircleFlow(grid, 0.0, 0.5);
  for (std::size_t i = 5; i < 35; ++i) f.valid[i] = 0;
  MissingFlowPolicy2DParams pp;
  pp.gap_fill_max_deg = 170.0;
  const CircleFlow all = Filled(MissingFlowPolicy2D(pp), f);
  EXPECT_EQ(all.valid, std::vector<std::uint8_t>(grid.size(), 1));
  pp.gap_fill_max_gain = 2.0;
  const CircleFlow bounded = Filled(MissingFlowPolicy2D(pp), f);
  EXPECT_EQ(bounded.valid[5], 1);
  EXPECT_EQ(bounded.valid[6], 1);
  EXPECT_EQ(bounded.valid[8], 0);
  EXPECT_EQ(bounded.valid[34], 1);
  EXPECT_EQ(bounded.valid[19], 0);  // 87.75 deg
  EXPECT_EQ(bounded.valid[20], 0);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (bounded.valid[i]) {
      EXPECT_NEAR(bounded.flow_rad_per_s[i], SingleWallFlow(grid.alpha_rad(i), 0.0, 0.5), 1e-12);
    }
  }
}

TEST(MissingFlowPolicy2D, GapFillingKeepsWhatNoPlaneInFrontExplains) {
  const BearingGrid grid(80);
  MissingFlowPolicy2DParams pp;
  pp.gap_fill_max_deg = 90.0;
  const MissingFlowPolicy2D policy(pp);
  // A run wider than the bound stays unmeasured.
  CircleFlow wide = SingleWallCircleFlow(grid, 0.0, 0.5);
  for (std::size_t i = 10; i < 31; ++i) wide.valid[i] = 0;  // 94.5 deg
  EXPECT_EQ(Filled(policy, wide).valid, wide.valid);
  CircleFlow narrow = wide;
  narrow.valid[10] = 1;  // 90 deg
  EXPECT_EQ(Filled(policy, narrow).valid, std::vector<std::uint8_t>(grid.size(), 1));
  // A run between measured zero flow (rays into open space): no plane is in front.
  CircleFlow open = SingleWallCircleFlow(grid, 0.0, 0.5);
  for (std::size_t i = 50; i < 60; ++i) open.valid[i] = 0;  // bearings 225-270 deg
  EXPECT_EQ(Filled(policy, open).valid, open.valid);
  // Edges on two surfaces that no plane in front joins: the wall on the left at
  // 1 m and, across the gap, flow of the opposite sign (the edge samples of the right
  // of the gap moved towards the front instead of the back).
  CircleFlow torn = SingleWallCircleFlow(grid, 0.0, 0.5);
  for (std::size_t i = 14; i < 26; ++i) torn.valid[i] = 0;
  for (std::size_t i = 26; i < 30; ++i) torn.flow_rad_per_s[i] = -torn.flow_rad_per_s[i];
  EXPECT_EQ(Filled(policy, torn).valid, torn.valid);
  // Nothing measured, and gap filling off: the flow comes back as it was.
  CircleFlow none(grid.size());
  none.valid.assign(grid.size(), 0);
  EXPECT_EQ(Filled(policy, none).valid, none.valid);
  EXPECT_EQ(Filled(MissingFlowPolicy2D(MissingFlowPolicy2DParams{}), wide).valid, wide.valid);
}

}  // namespace
}  // namespace wallflow::control
