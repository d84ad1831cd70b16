// The paper's law (control/wall_law_2d.h) and its building blocks against closed forms,
// finite differences and planar geometry.
#include "tests/control/q_closed_form.h"
#include "control/wall_law_2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <tuple>

#include "control/frames.h"
#include "control/single_wall.h"
#include "control/unicycle.h"

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;

using testing::QClosedForm;

std::vector<double> Lambda(const BearingGrid& grid, double theta) {
  std::vector<double> l(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) l[i] = SingleWallLambda(grid.alpha_rad(i), theta);
  return l;
}

// A random mask that is antipodally symmetric (as Kappa's validity always is),
// with about `keep` of the bearing pairs present.
std::vector<std::uint8_t> RandomSymmetricMask(const BearingGrid& grid, std::mt19937& rng,
                                              double keep) {
  std::bernoulli_distribution b(keep);
  std::vector<std::uint8_t> m(grid.size());
  for (std::size_t i = 0; i < grid.size() / 2; ++i) {
    m[i] = m[grid.antipode(i)] = b(rng) ? 1 : 0;
  }
  return m;
}

std::vector<std::uint8_t> Full(const BearingGrid& grid) {
  return std::vector<std::uint8_t>(grid.size(), 1);
}

WallLaw2DParams NoDistance(WallSide side) {
  WallLaw2DParams p;
  p.side = side;
  p.distance_control = false;
  return p;
}

std::string EstimatorName(MuEstimator e) {
  switch (e) {
    case MuEstimator::kPaperCscSquared: return "PaperCscSquared";
    case MuEstimator::kHarmonicFit: return "HarmonicFit";
    case MuEstimator::kModelFit: return "ModelFit";
  }
  return "Unknown";
}

std::string FormName(DerivativeForm f) {
  switch (f) {
    case DerivativeForm::kPaperTan: return "PaperTan";
    case DerivativeForm::kRegularizedTan: return "RegularizedTan";
    case DerivativeForm::kModelFit: return "ModelFit";
  }
  return "Unknown";
}

constexpr MuEstimator kEstimators[] = {MuEstimator::kPaperCscSquared, MuEstimator::kHarmonicFit,
                                       MuEstimator::kModelFit};

// ---------------------------------------------------------------- mu (eq (2))

class EstimateMuOnTheFullCircle : public ::testing::TestWithParam<MuEstimator> {};

TEST_P(EstimateMuOnTheFullCircle, RecoversVOverDFromIdealFlow) {
  // kappa = mu sin a sin(a + theta) is a trig polynomial of degree 2, integrated
  // exactly by the N = 80 rule; csc^2 kappa^2 = mu^2 sin^2(a + theta) likewise. Only
  // rounding remains (csc^2 up to 650 on the grid times 1e-16).
  constexpr double kRelTol = 1e-12;
  const BearingGrid grid(80);
  for (double d : {0.25, 1.0, 4.0}) {
    for (double v : {0.2, 1.0, 3.0}) {
      for (int t = 0; t < 36; ++t) {
        const double theta = 2 * kPi * t / 36 + 0.01;
        const ExtendedFlow k = Kappa(SingleWallCircleFlow(grid, theta, v / d),
                                     AntipodePolicy::kRequireBoth);
        EXPECT_NEAR(EstimateMu(grid, k, GetParam()), v / d, kRelTol * v / d)
            << "theta=" << theta << " d=" << d;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Estimators, EstimateMuOnTheFullCircle, ::testing::ValuesIn(kEstimators),
                         [](const auto& param_info) { return EstimatorName(param_info.param); });

TEST(EstimateMu, FitsAreExactOnPartialMasksAndCscSquaredIsNot) {
  // The fits solve a consistent linear system on any mask that determines them;
  // eq (2) scaled by the seen fraction is exact only for a uniform csc^2 kappa^2.
  constexpr double kRelTol = 1e-10;
  const BearingGrid grid(80);
  std::mt19937 rng(7);
  double worst_csc = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const double theta = 2 * kPi * trial / 50 + 0.05;
    CircleFlow flow = SingleWallCircleFlow(grid, theta, 2.0);
    ExtendedFlow k = Kappa(flow, AntipodePolicy::kRequireBoth);
    k.valid = RandomSymmetricMask(grid, rng, 0.4);
    EXPECT_NEAR(EstimateMu(grid, k, MuEstimator::kHarmonicFit), 2.0, kRelTol * 2.0);
    EXPECT_NEAR(EstimateMu(grid, k, MuEstimator::kModelFit), 2.0, kRelTol * 2.0);
    worst_csc = std::max(worst_csc, std::abs(EstimateMu(grid, k, MuEstimator::kPaperCscSquared) - 2.0));
  }
  EXPECT_GT(worst_csc, 0.05) << "eq (2) on a partial mask should show its bias";
}

TEST(EstimateMu, NoValidSamplesGiveZero) {
  const BearingGrid grid(16);
  ExtendedFlow k{std::vector<double>(16, 1.0), std::vector<std::uint8_t>(16, 0)};
  for (auto est : {MuEstimator::kPaperCscSquared, MuEstimator::kHarmonicFit,
                   MuEstimator::kModelFit}) {
    EXPECT_EQ(EstimateMu(grid, k, est), 0.0);
  }
}

// ------------------------------------------------------------------ kappa (eq 1)

TEST(Kappa, AntipodePolicies) {
  const BearingGrid grid(8);
  CircleFlow flow(8);
  for (std::size_t i = 0; i < 8; ++i) flow.flow_rad_per_s[i] = 1.0 + i;
  flow.valid[1] = 0;  // antipode of 1 is 5
  const ExtendedFlow both = Kappa(flow, AntipodePolicy::kRequireBoth);
  EXPECT_EQ(both.valid[1], 0);
  EXPECT_EQ(both.valid[5], 0);
  EXPECT_EQ(both.valid[0], 1);
  EXPECT_DOUBLE_EQ(both.kappa[0], 1.0 + 5.0);
  const ExtendedFlow one = Kappa(flow, AntipodePolicy::kOneSided);
  EXPECT_EQ(one.valid[1], 1);
  EXPECT_EQ(one.valid[5], 1);
  EXPECT_DOUBLE_EQ(one.kappa[1], 6.0);  // only sample 5 (flow 6) measured
  EXPECT_DOUBLE_EQ(one.kappa[5], 6.0);
}

TEST(Kappa, RejectsMismatchedSizesAndNonFiniteValidSamples) {
  CircleFlow flow(8);
  flow.valid.resize(7);
  EXPECT_THROW(Kappa(flow, AntipodePolicy::kRequireBoth), std::invalid_argument);
  CircleFlow nan_flow(8);
  nan_flow.flow_rad_per_s[3] = std::nan("");
  try {
    Kappa(nan_flow, AntipodePolicy::kRequireBoth);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample 3"), std::string::npos) << e.what();
  }
  nan_flow.valid[3] = 0;  // an invalid sample's value is never read
  EXPECT_NO_THROW(Kappa(nan_flow, AntipodePolicy::kRequireBoth));
}

// ------------------------------------------------------------- E and q (7), (8)

TEST(EvaluateReference, FullMaskIsEquationSevenAndItsClosedForm) {
  // Independent sum of eq (7) and the closed form; the grid rule is exact for these
  // degree-4 trig polynomials, so only rounding (amplified by tan up to 25) remains.
  constexpr double kTol = 1e-12;
  const BearingGrid grid(80);
  const double h = grid.step_rad();
  for (double tr : {0.0, kPi / 2, kPi, 3 * kPi / 2, 0.3, 5.0}) {
    for (int t = 0; t < 60; ++t) {
      const double theta = 2 * kPi * t / 60 + 0.02;
      const std::vector<double> l = Lambda(grid, theta);
      double q7 = 0.0;
      for (std::size_t i = 0; i < grid.size(); ++i) {
        const double a = grid.alpha_rad(i);
        q7 -= h * (l[i] - std::sin(a) * std::sin(a + tr)) * l[grid.quarter(i)] * std::tan(a);
      }
      const CostAndCommand r =
          EvaluateReference(grid, l, Full(grid), tr, DerivativeForm::kPaperTan, 0.2);
      EXPECT_NEAR(r.q, q7, kTol) << "theta=" << theta << " tr=" << tr;
      EXPECT_NEAR(r.q, QClosedForm(theta, tr), kTol) << "theta=" << theta << " tr=" << tr;
      const CostAndCommand m =
          EvaluateReference(grid, l, Full(grid), tr, DerivativeForm::kModelFit, 0.2);
      EXPECT_NEAR(m.q, QClosedForm(theta, tr), kTol) << "model fit, theta=" << theta;
      EXPECT_NEAR(m.cost, r.cost, kTol);
      EXPECT_EQ(r.usable, grid.size());
    }
  }
}

TEST(EvaluateReference, CostIsEquationEightOnTheFullCircle) {
  // E = 1/2 int (lambda - lambda_r)^2 with lambda = sin a sin(a + t):
  // int lambda(t) lambda(s) = (pi/4)(2 cos(t - s) + cos(t + s))... evaluated here by
  // fine independent quadrature instead (5000 midpoints, exact for degree 4).
  constexpr double kTol = 1e-12;
  const BearingGrid grid(80);
  for (double tr : {0.0, 3 * kPi / 2, 1.1}) {
    for (double theta : {0.0, 0.7, 2.5, 4.0}) {
      double e = 0.0;
      constexpr int kFine = 5000;
      for (int k = 0; k < kFine; ++k) {
        const double a = 2 * kPi * (k + 0.5) / kFine;
        const double dl = SingleWallLambda(a, theta) - SingleWallLambda(a, tr);
        e += 0.5 * dl * dl * 2 * kPi / kFine;
      }
      const CostAndCommand r = EvaluateReference(grid, Lambda(grid, theta), Full(grid), tr,
                                                 DerivativeForm::kPaperTan, 0.2);
      EXPECT_NEAR(r.cost, e, kTol) << "theta=" << theta << " tr=" << tr;
    }
  }
}

TEST(EvaluateReference, QIsMinusDerivativeOfCostWithAndWithoutMasks) {
  // The Section 3 sum is a differentiable function of theta through lambda(a; theta);
  // the paper's tan/cot terms are its exact derivative sample by sample (key
  // identity). Central differences, step 1e-5: error ~1e-10 * |E'''| + 1e-16 / 1e-5.
  constexpr double kStep = 1e-5;
  constexpr double kTol = 2e-9;
  const BearingGrid grid(80);
  std::mt19937 rng(42);
  int masked_cases = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const auto mask = trial == 0 ? Full(grid) : RandomSymmetricMask(grid, rng, 0.6);
    std::uniform_real_distribution<double> ang(0.0, 2 * kPi);
    const double tr = trial % 2 ? ang(rng) : 0.0;
    const double theta = ang(rng);
    for (auto form : {DerivativeForm::kPaperTan, DerivativeForm::kModelFit}) {
      auto cost = [&](double t) {
        return EvaluateReference(grid, Lambda(grid, t), mask, tr, form, 0.2).cost;
      };
      const CostAndCommand r = EvaluateReference(grid, Lambda(grid, theta), mask, tr, form, 0.2);
      if (r.usable == 0) continue;
      const double fd = (cost(theta + kStep) - cost(theta - kStep)) / (2 * kStep);
      EXPECT_NEAR(r.q, -fd, kTol) << "trial " << trial << " form " << static_cast<int>(form);
      if (trial > 0) ++masked_cases;
    }
  }
  EXPECT_GT(masked_cases, 50);
}

TEST(EvaluateReference, SectionThreeUsesOnlyQuarterTurnPairs) {
  // Only lambda at a and a + pi/2 both valid enters: with the samples in the first
  // quadrant alone valid (and their antipodes), no pair exists and nothing is usable.
  const BearingGrid grid(80);
  std::vector<std::uint8_t> mask(80, 0);
  for (std::size_t i = 0; i < 20; ++i) mask[i] = mask[grid.antipode(i)] = 1;
  const CostAndCommand r = EvaluateReference(grid, Lambda(grid, 0.5), mask, 0.0,
                                             DerivativeForm::kPaperTan, 0.2);
  EXPECT_EQ(r.usable, 0u);
  EXPECT_EQ(r.q, 0.0);
  const auto delta = UsableSet(grid, mask);
  for (auto d : delta) EXPECT_EQ(d, 0);
}

TEST(EvaluateReference, SectionThreeSecondDerivativeAtReferenceIsPositive) {
  // d2E/dtheta2 at theta_r = int over the first-quadrant pieces of
  // [sin^2(2a + tr) + sin^2(tr)] da (docs/control-2d.md; the paper prints twice this
  // because its E omits the 1/2). Reference: that integrand summed over the first-
  // quadrant samples with delta = 1; the FD step 1e-4 gives error ~1e-8 * |E''''|.
  constexpr double kStep = 1e-4;
  constexpr double kTol = 1e-6;
  const BearingGrid grid(80);
  std::mt19937 rng(3);
  for (int trial = 0; trial < 30; ++trial) {
    const auto mask = RandomSymmetricMask(grid, rng, 0.7);
    const auto delta = UsableSet(grid, mask);
    const double tr = 2 * kPi * trial / 30;
    double ref = 0.0;
    for (std::size_t i = 0; i < grid.size() / 4; ++i) {
      const double a = grid.alpha_rad(i);
      if (delta[i]) {
        ref += grid.step_rad() * (std::pow(std::sin(2 * a + tr), 2) + std::pow(std::sin(tr), 2));
      }
    }
    auto cost = [&](double t) {
      return EvaluateReference(grid, Lambda(grid, t), mask, tr, DerivativeForm::kPaperTan, 0.2)
          .cost;
    };
    const double d2 = (cost(tr + kStep) - 2 * cost(tr) + cost(tr - kStep)) / (kStep * kStep);
    EXPECT_NEAR(d2, ref, kTol) << "trial " << trial;
    bool any = false;
    for (auto d : delta) any = any || d;
    if (any) {
      EXPECT_GT(d2, 0.0);
    }
  }
}

TEST(EvaluateReference, RegularizedTanTendsToThePaperForm) {
  // With eps -> 0 the regularised tan converges to tan on every sample (the grid
  // keeps |cos a| >= sin(pi/80) = 0.039): relative change eps^2 / cos^2 <= 7e-5 at 3e-4.
  const BearingGrid grid(80);
  for (double theta : {0.3, 2.0, 4.5}) {
    const auto l = Lambda(grid, theta);
    const double paper = EvaluateReference(grid, l, Full(grid), 0.0, DerivativeForm::kPaperTan, 1).q;
    const double reg =
        EvaluateReference(grid, l, Full(grid), 0.0, DerivativeForm::kRegularizedTan, 3e-4).q;
    EXPECT_NEAR(reg, paper, 1e-4 * std::abs(paper) + 1e-12) << "theta=" << theta;
    const double reg_default =
        EvaluateReference(grid, l, Full(grid), 0.0, DerivativeForm::kRegularizedTan, 0.2).q;
    EXPECT_EQ(std::signbit(reg_default), std::signbit(paper)) << "theta=" << theta;
  }
}

// ----------------------------------------------------------------- the controller

// ----------------------------------------------------------------- the law

class LawOnIdealFlow
    : public ::testing::TestWithParam<std::tuple<DerivativeForm, MuEstimator>> {};

TEST_P(LawOnIdealFlow, GivesTheClosedFormQ) {
  // mu is estimated (exactly, from ideal flow), lambda = kappa / mu, eq (7).
  constexpr double kTol = 1e-11;
  const BearingGrid grid(80);
  WallLaw2DParams p = NoDistance(WallSide::kLeft);
  p.derivative_form = std::get<0>(GetParam());
  p.mu_estimator = std::get<1>(GetParam());
  p.steering_gain = 2.0;
  const WallLaw2D law(p);
  for (int t = 0; t < 24; ++t) {
    const double theta = 2 * kPi * t / 24 + 0.1;
    const Command2D c = law.Update(SingleWallCircleFlow(grid, theta, 0.8));
    ASSERT_TRUE(c.flow_available);
    EXPECT_NEAR(c.q, QClosedForm(theta, 0.0), kTol) << "theta=" << theta;
    EXPECT_NEAR(c.yaw_rate_rad_per_s, 2.0 * c.q, 1e-15);
    EXPECT_NEAR(c.mu_per_s, 0.8, 1e-12);
    EXPECT_EQ(c.side, WallSide::kLeft);
    EXPECT_EQ(c.theta_ref_rad, 0.0);
    EXPECT_DOUBLE_EQ(c.usable_fraction, 1.0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    FormsAndEstimators, LawOnIdealFlow,
    ::testing::Combine(::testing::Values(DerivativeForm::kPaperTan, DerivativeForm::kModelFit),
                       ::testing::ValuesIn(kEstimators)),
    [](const auto& param_info) {
      return FormName(std::get<0>(param_info.param)) + "_" +
             EstimatorName(std::get<1>(param_info.param));
    });

TEST(WallLaw2D, SwitchingPicksTheSideOfTheWall) {
  // E_left - E_right = -int lambda(t) (lambda(0) - lambda(pi)) = -2 int lambda(t) sin^2 a
  // = -(3 pi / 2) cos t: the left reference wins exactly when cos(theta) > 0, i.e.
  // when the wall is on the left of the direction of motion.
  const BearingGrid grid(80);
  const WallLaw2D wf(NoDistance(WallSide::kAuto));
  for (int t = 0; t < 72; ++t) {
    const double theta = 2 * kPi * (t + 0.5) / 72;
    const Command2D c = wf.Update(SingleWallCircleFlow(grid, theta, 1.0));
    EXPECT_EQ(c.side, std::cos(theta) > 0 ? WallSide::kLeft : WallSide::kRight)
        << "theta=" << theta;
    EXPECT_NEAR(c.cost_left - c.cost_right, -1.5 * kPi * std::cos(theta), 1e-12);
    EXPECT_DOUBLE_EQ(c.theta_ref_rad, c.side == WallSide::kLeft ? 0.0 : kPi);
  }
  // Exactly perpendicular (cos = 0): a tie, which goes to the left.
  const Command2D tie = wf.Update(SingleWallCircleFlow(grid, kPi / 2, 1.0));
  EXPECT_NEAR(tie.cost_left, tie.cost_right, 1e-12);
}

// Mirror image of a flow: reflecting the body y axis maps bearing a to -a (sample i
// to N-1-i on the half-step grid) and reverses the sense of the flow.
CircleFlow Mirror(const CircleFlow& f) {
  const std::size_t n = f.size();
  CircleFlow m(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.flow_rad_per_s[i] = -f.flow_rad_per_s[n - 1 - i];
    m.valid[i] = f.valid[n - 1 - i];
  }
  return m;
}

TEST(WallLaw2D, MirrorSymmetryFixesTheRightHandReference) {
  // Under the mirror, heading theta becomes pi - theta and yaw rates change sign, so
  // the mirrored command must be -q with theta_r -> pi - theta_r and the sides swapped.
  // Arbitrary (noisy, partly invalid) flows, distance control on.
  const BearingGrid grid(80);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::bernoulli_distribution drop(0.15);
  WallLaw2DParams p;
  p.mu_ref_per_s = 0.9;
  p.gain_k_s = 1.5;
  for (auto side : {WallSide::kLeft, WallSide::kRight, WallSide::kAuto}) {
    p.side = side;
    WallLaw2DParams pm = p;
    pm.side = side == WallSide::kLeft    ? WallSide::kRight
              : side == WallSide::kRight ? WallSide::kLeft
                                         : WallSide::kAuto;
    const WallLaw2D wf(p), wfm(pm);
    for (int trial = 0; trial < 40; ++trial) {
      CircleFlow f = SingleWallCircleFlow(grid, 2 * kPi * trial / 40, 0.5 + trial * 0.03);
      for (std::size_t i = 0; i < f.size(); ++i) {
        f.flow_rad_per_s[i] += noise(rng);
        f.valid[i] = drop(rng) ? 0 : 1;
      }
      const Command2D c = wf.Update(f);
      const Command2D cm = wfm.Update(Mirror(f));
      ASSERT_EQ(c.flow_available, cm.flow_available);
      EXPECT_NEAR(cm.q, -c.q, 1e-9) << "trial " << trial;
      EXPECT_NEAR(cm.mu_per_s, c.mu_per_s, 1e-12);
      EXPECT_NEAR(std::remainder(cm.theta_ref_rad - (kPi - c.theta_ref_rad), 2 * kPi), 0.0,
                  1e-12);
      if (side == WallSide::kAuto && std::abs(c.cost_left - c.cost_right) > 1e-9) {
        EXPECT_NE(cm.side, c.side) << "trial " << trial;
      }
    }
  }
}

TEST(WallLaw2D, DistanceRegulationRetreatsWhenTooCloseOnBothSides) {
  // Parallel to the wall (theta = 0 left, pi right). Too close: mu > mu_r, so
  // theta_r = atan(k (mu_r - mu)) < 0 on the left (a heading away from the wall): the
  // vehicle must turn right (q < 0) with the wall on its left and left (q > 0) with
  // the wall on its right. Too far: the opposite.
  const BearingGrid grid(80);
  WallLaw2DParams p;
  p.mu_ref_per_s = 1.0;
  p.gain_k_s = 2.0;
  for (auto side : {WallSide::kLeft, WallSide::kRight, WallSide::kAuto}) {
    p.side = side;
    const WallLaw2D wf(p);
    for (double mu : {0.4, 0.8, 1.25, 3.0}) {
      const bool wall_left = side != WallSide::kRight;
      const double theta = wall_left ? 0.0 : kPi;
      // In kAuto mode put the wall on the left.
      const Command2D c = wf.Update(SingleWallCircleFlow(grid, theta, mu));
      const double base = std::atan(2.0 * (1.0 - mu));
      EXPECT_EQ(c.side, wall_left ? WallSide::kLeft : WallSide::kRight);
      EXPECT_NEAR(std::remainder(c.theta_ref_rad - (wall_left ? base : kPi - base), 2 * kPi),
                  0.0, 1e-12);
      const bool too_close = mu > 1.0;
      const double away_sign = wall_left ? -1.0 : 1.0;  // yaw sign that turns away
      EXPECT_GT(c.q * away_sign * (too_close ? 1.0 : -1.0), 0.0)
          << "mu=" << mu << " side=" << static_cast<int>(side) << " q=" << c.q;
      // And the closed form with the distance-regulated reference, for the paper's
      // literal derivative (exact on ideal flow up to rounding).
      WallLaw2DParams pp = p;
      pp.derivative_form = DerivativeForm::kPaperTan;
      const double tr = wall_left ? base : kPi - base;
      EXPECT_NEAR(WallLaw2D(pp).Update(SingleWallCircleFlow(grid, theta, mu)).q,
                  QClosedForm(theta, tr), 1e-12)
          << "mu=" << mu;
    }
    // At the desired distance and parallel: an equilibrium.
    const Command2D eq = wf.Update(SingleWallCircleFlow(grid, side == WallSide::kRight ? kPi : 0.0, 1.0));
    EXPECT_NEAR(eq.q, 0.0, 1e-12);
  }
}

// Closed loop on the single infinite wall: y = 0 line, vehicle at height y above it
// (wall on the right when heading +x) or below y_wall (wall on the left).
TEST(WallLaw2D, ClosedLoopSettlesAtTheDesiredDistanceOnEitherSide) {
  const BearingGrid grid(80);
  const double v = 1.0, d_desired = 1.5, dt = 0.05;
  const Unicycle uni(v);
  for (bool wall_left : {true, false}) {
    WallLaw2DParams p;
    p.side = WallSide::kAuto;
    p.mu_ref_per_s = v / d_desired;
    p.gain_k_s = 2.0;
    const WallLaw2D wf(p);
    UnicycleState s;
    s.p_W = {0.0, wall_left ? -0.6 : 0.6};  // wall is the line y = 0
    s.yaw_rad = wall_left ? 0.4 : -0.4;
    for (int k = 0; k < 1200; ++k) {  // 60 s
      const double d = std::abs(s.p_W.y());
      ASSERT_GT(d, 0.05) << "collision at step " << k;
      // Wall on the left: wall direction +x, theta = yaw. On the right: theta = yaw + pi.
      const double theta = wall_left ? s.yaw_rad : s.yaw_rad + kPi;
      const Command2D c = wf.Update(SingleWallCircleFlow(grid, theta, v / d));
      s = uni.Step(s, c.yaw_rate_rad_per_s, dt);
    }
    EXPECT_NEAR(std::abs(s.p_W.y()), d_desired, 1e-3) << "wall_left=" << wall_left;
    EXPECT_NEAR(std::remainder(s.yaw_rad, 2 * kPi), 0.0, 1e-3);
    EXPECT_GT(s.p_W.x(), 40.0) << "moving forward along +x";
  }
}

TEST(WallLaw2D, TexturelessSamplesSwitchToTheSectionThreeForm) {
  // A textureless stretch of wall: the rays that hit it measure nothing. With
  // kRequireBoth, kappa is missing at those bearings and their antipodes; mu from the
  // fit is still exact, so q must equal the Section 3 q of the exact lambda on that
  // kappa mask, summed here independently as eq (7) restricted to delta.
  constexpr double kTol = 1e-12;
  const BearingGrid grid(80);
  WallLaw2DParams p = NoDistance(WallSide::kLeft);
  p.derivative_form = DerivativeForm::kPaperTan;
  const WallLaw2D wf(p);
  for (double theta : {0.2, 0.9, -0.5}) {
    CircleFlow f = SingleWallCircleFlow(grid, theta, 1.3);
    for (std::size_t i = 0; i < grid.size(); ++i) {
      const double a = grid.alpha_rad(i);
      // Wall rays between 40 and 100 deg (body frame) are textureless.
      if (f.flow_rad_per_s[i] != 0.0 && a > 40 * kPi / 180 && a < 100 * kPi / 180) f.valid[i] = 0;
    }
    const Command2D c = wf.Update(f);
    ASSERT_TRUE(c.flow_available);
    EXPECT_NEAR(c.mu_per_s, 1.3, 1e-12);
    const ExtendedFlow k = Kappa(f, AntipodePolicy::kRequireBoth);
    double q = 0.0;
    std::size_t n_delta = 0;
    for (std::size_t i = 0; i < grid.size(); ++i) {
      const std::size_t j = grid.quarter(i);
      if (!(k.valid[i] && k.valid[j])) continue;
      ++n_delta;
      const double a = grid.alpha_rad(i);
      q -= grid.step_rad() * (SingleWallLambda(a, theta) - std::pow(std::sin(a), 2)) *
           SingleWallLambda(a + kPi / 2, theta) * std::tan(a);
    }
    EXPECT_LT(n_delta, grid.size());
    EXPECT_NEAR(c.q, q, kTol) << "theta=" << theta;
    EXPECT_DOUBLE_EQ(c.usable_fraction, static_cast<double>(n_delta) / grid.size());
    EXPECT_LT(c.q * theta, 0.0) << "still steers back to parallel";
  }
}

TEST(WallLaw2D, NoUsableFlowGivesNoCommand) {
  const BearingGrid grid(80);
  const WallLaw2D wf(WallLaw2DParams{});
  CircleFlow none = SingleWallCircleFlow(grid, 0.3, 1.0);
  std::fill(none.valid.begin(), none.valid.end(), 0);
  Command2D c = wf.Update(none);
  EXPECT_FALSE(c.flow_available);
  EXPECT_EQ(c.q, 0.0);
  EXPECT_EQ(c.yaw_rate_rad_per_s, 0.0);
  EXPECT_EQ(c.usable_fraction, 0.0);
  // Valid zero flow everywhere (open space): mu = 0, no direction.
  CircleFlow zero(80);
  c = wf.Update(zero);
  EXPECT_FALSE(c.flow_available);
  EXPECT_EQ(c.q, 0.0);
  EXPECT_DOUBLE_EQ(c.usable_fraction, 1.0);
}

TEST(WallLaw2D, YawRateIsClamped) {
  const BearingGrid grid(80);
  WallLaw2DParams p = NoDistance(WallSide::kLeft);
  p.steering_gain = 10.0;
  p.max_yaw_rate_rad_per_s = 0.25;
  const WallLaw2D wf(p);
  const Command2D c = wf.Update(SingleWallCircleFlow(grid, 1.0, 1.0));
  EXPECT_LT(c.q, -0.1);
  EXPECT_EQ(c.yaw_rate_rad_per_s, -0.25);
}

TEST(WallLaw2D, BadParametersThrowNamingThem) {
  auto expect_throw_naming = [](WallLaw2DParams p, const std::string& name) {
    try {
      WallLaw2D wf(p);
      ADD_FAILURE() << "no throw for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  WallLaw2DParams p;
  p.mu_ref_per_s = -1.0;
  expect_throw_naming(p, "mu_ref_per_s");
  p = {};
  p.gain_k_s = 0.0;
  expect_throw_naming(p, "gain_k_s");
  p = {};
  p.steering_gain = std::nan("");
  expect_throw_naming(p, "steering_gain");
  p = {};
  p.max_yaw_rate_rad_per_s = 0.0;
  expect_throw_naming(p, "max_yaw_rate_rad_per_s");
  p = {};
  p.tan_regularization = std::numeric_limits<double>::infinity();
  expect_throw_naming(p, "tan_regularization");
  p = {};
  p.min_mu_per_s = -1e-3;
  expect_throw_naming(p, "min_mu_per_s");
}


// ------------------------------------------- masked followed wall (docs/closed-loop.md)

namespace masked {

// Translational flow of a static point at range r, bearing a, for forward motion at
// v: a_dot = (v / r) sin a (anticlockwise positive). Two infinite parallel walls,
// y = +y_left and y = -y_right, the vehicle at (x, 0) with yaw; rays that hit a wall
// inside [gap_lo, gap_hi] in x are textureless (valid = 0).
CircleFlow CorridorFlow(const BearingGrid& grid, double x, double yaw, double v, double y_left,
                        double y_right, double gap_lo, double gap_hi, bool gap_left,
                        bool gap_right) {
  CircleFlow f(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double a = grid.alpha_rad(i);
    const double psi = yaw + a;
    const bool left = std::sin(psi) > 0;
    const double r = (left ? y_left : y_right) / std::abs(std::sin(psi));
    const double hit_x = x + r * std::cos(psi);
    f.flow_rad_per_s[i] = v / r * std::sin(a);
    const bool masked = left ? gap_left : gap_right;
    f.valid[i] = (masked && hit_x > gap_lo && hit_x < gap_hi) ? 0 : 1;
  }
  return f;
}

}  // namespace masked

TEST(KappaBelievedWall, DropsPairsWhoseMissingMemberHitTheBelievedWall) {
  // Corridor: left wall at 1 m (followed), right wall at 3 m, a textureless stretch on
  // the left wall only. Exact kappa = (mu_l - mu_r) sin a sin(a + theta) (the left wall
  // with heading theta plus the right wall, heading theta + pi). kBelievedWall must keep
  // every surviving pair exact and drop exactly the pairs with a textureless left
  // member; kOneSided keeps those with the right wall's flow alone (-mu_r sin a sin(a + t)).
  constexpr double kTol = 1e-12;  // sums of two doubles
  const BearingGrid grid(80);
  const double v = 0.5, yl = 1.0, yr = 3.0, yaw = 0.15;
  const CircleFlow f = masked::CorridorFlow(grid, 0.0, yaw, v, yl, yr, -1.0, 2.0, true, false);
  const ExtendedFlow b = Kappa(f, AntipodePolicy::kBelievedWall, yaw);
  const ExtendedFlow o = Kappa(f, AntipodePolicy::kOneSided);
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double a = grid.alpha_rad(i);
    const double exact = (v / yl - v / yr) * std::sin(a) * std::sin(a + yaw);
    const bool pair_complete = f.valid[i] && f.valid[grid.antipode(i)];
    if (pair_complete) {
      EXPECT_TRUE(b.valid[i]);
      EXPECT_NEAR(b.kappa[i], exact, kTol) << "i=" << i;
    } else {
      // The missing member is on the left wall, which is the believed one.
      EXPECT_FALSE(b.valid[i]) << "i=" << i;
      ++dropped;
      ASSERT_TRUE(o.valid[i]);
      EXPECT_NEAR(o.kappa[i], -v / yr * std::sin(a) * std::sin(a + yaw), kTol) << "i=" << i;
    }
  }
  EXPECT_GT(dropped, 0u);
  // Without a belief it is kOneSided, bit for bit.
  const ExtendedFlow nb = Kappa(f, AntipodePolicy::kBelievedWall, std::nullopt);
  EXPECT_EQ(nb.kappa, o.kappa);
  EXPECT_EQ(nb.valid, o.valid);
}

TEST(KappaBelievedWall, KeepsTheOneSidedSumWhereTheMissingRayEscaped) {
  // The paper's Section 3 scene through a camera: one wall, the other half of the
  // circle is sky (unmeasured). The missing members lie off the believed wall's arc,
  // so every pair is one-sided and kappa is the exact single-wall kappa.
  constexpr double kTol = 1e-15;
  const BearingGrid grid(80);
  for (double theta : {0.0, 0.4, 2.8}) {
    CircleFlow f = SingleWallCircleFlow(grid, theta, 0.7);
    for (std::size_t i = 0; i < grid.size(); ++i) {
      if (!(std::sin(grid.alpha_rad(i) + theta) > 0)) f.valid[i] = 0;  // sky
    }
    const double believed_theta = theta + 0.2;  // a belief need not be exact
    const ExtendedFlow b = Kappa(f, AntipodePolicy::kBelievedWall, believed_theta);
    for (std::size_t i = 0; i < grid.size(); ++i) {
      const double a = grid.alpha_rad(i);
      // Pairs whose wall ray lies within 0.2 rad of the arc's ends may be dropped
      // (the belief is 0.2 off); every other pair must be kept and exact.
      if (std::abs(std::sin(a + theta)) < std::sin(0.25)) continue;
      ASSERT_TRUE(b.valid[i]) << "theta=" << theta << " i=" << i;
      EXPECT_NEAR(b.kappa[i], 0.7 * std::sin(a) * std::sin(a + theta), kTol);
    }
  }
}

TEST(FitSingleWall, ExactOnAnyMaskAndCoverageIsOneOnTheFullCircle) {
  // The basis sin^2 a, sin a cos a is a trig polynomial of degree 2: its Gram matrix
  // on 80 equally spaced points equals the integrals (3 pi / 4, pi / 4) to rounding.
  constexpr double kTol = 1e-12;
  const BearingGrid grid(80);
  std::mt19937 rng(5);
  for (double theta : {0.1, 1.7, 3.5, 5.9}) {
    const ExtendedFlow full =
        Kappa(SingleWallCircleFlow(grid, theta, 0.8), AntipodePolicy::kRequireBoth);
    const SingleWallFit f = FitSingleWall(grid, full);
    ASSERT_TRUE(f.ok);
    EXPECT_NEAR(f.mu_per_s, 0.8, kTol);
    EXPECT_NEAR(std::remainder(f.theta_rad - theta, 2 * kPi), 0.0, kTol);
    EXPECT_NEAR(f.coverage, 1.0, kTol);
    ExtendedFlow part = full;
    part.valid = RandomSymmetricMask(grid, rng, 0.3);
    const SingleWallFit g = FitSingleWall(grid, part);
    ASSERT_TRUE(g.ok);
    EXPECT_NEAR(g.mu_per_s, 0.8, kTol);
    EXPECT_NEAR(std::remainder(g.theta_rad - theta, 2 * kPi), 0.0, kTol);
    EXPECT_LT(g.coverage, 1.0);
    EXPECT_GT(g.coverage, 0.0);
  }
  // Only the samples within 20 deg of the heading and the tail: sin^4 over that set is
  // ~4 int_0^0.35 a^4 da, about 3e-3 of the full circle's 3 pi / 4.
  ExtendedFlow narrow = Kappa(SingleWallCircleFlow(grid, 0.3, 1.0), AntipodePolicy::kRequireBoth);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    narrow.valid[i] = std::abs(std::sin(grid.alpha_rad(i))) < std::sin(20 * kPi / 180) ? 1 : 0;
  }
  EXPECT_LT(FitSingleWall(grid, narrow).coverage, 0.02);
}

TEST(WallLaw2D, RegulationUsesTheFloorAndOptionallyNormalisesByIt) {
  // A wall 4 m away measured (mu = 0.125) where the floor says at most 1.05 m
  // (mu >= 0.476): theta_r must come from the floor; with lambda_on_regulated_mu,
  // lambda = kappa / floor enters eq (7) (EvaluateReference, itself checked against
  // the closed form above).
  constexpr double kTol = 1e-12;
  const BearingGrid grid(80);
  const double mu = 0.125, floor = 0.5 / 1.05;
  WallLaw2DParams p;
  p.side = WallSide::kLeft;
  p.mu_ref_per_s = 0.5;
  const WallLaw2D law(p);
  const CircleFlow f = SingleWallCircleFlow(grid, 0.2, mu);
  const ExtendedFlow k = Kappa(f, AntipodePolicy::kRequireBoth);
  const SingleWallFit fit = FitSingleWall(grid, k);
  for (bool normalise : {false, true}) {
    const Command2D c = law.Steer(grid, k, fit, WallSide::kLeft, LawModifiers{floor, normalise});
    EXPECT_NEAR(c.mu_per_s, mu, kTol);
    EXPECT_NEAR(c.mu_regulation_per_s, floor, kTol);
    const double theta_r = std::atan(p.gain_k_s * (0.5 - floor));
    EXPECT_NEAR(c.theta_ref_rad, theta_r, kTol);
    std::vector<double> lambda(grid.size());
    for (std::size_t i = 0; i < grid.size(); ++i) lambda[i] = k.kappa[i] / (normalise ? floor : mu);
    const CostAndCommand ref = EvaluateReference(grid, lambda, k.valid, theta_r,
                                                 p.derivative_form, p.tan_regularization);
    EXPECT_NEAR(c.q, ref.q, kTol) << "normalise=" << normalise;
  }
  // Without a floor the measured mu regulates, and a floor below mu changes nothing.
  EXPECT_NEAR(law.Steer(grid, k, fit, WallSide::kLeft).mu_regulation_per_s, mu, kTol);
  EXPECT_EQ(law.Steer(grid, k, fit, WallSide::kLeft, LawModifiers{0.1, true}).q,
            law.Steer(grid, k, fit, WallSide::kLeft).q);
}

}  // namespace
}  // namespace wallflow::control
