// q(theta) curves: masks, equilibria, stability and basins against the paper's
// printed results and closed forms.
#include "control/qcurve.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;
// Brent's refinement to 1e-14 on a curve with slope O(1): equilibria to ~1e-12.
constexpr double kTolTheta_rad = 1e-9;
// Central-difference slope with step 1e-6: error ~1e-10 relative.
constexpr double kTolSlope = 1e-7;

double Q(double theta, double theta_ref, const std::vector<std::uint8_t>& mask = {}) {
  static const BearingGrid grid(80);
  return QForSingleWall(grid, theta, theta_ref, mask);
}

// dq/dtheta of the closed form (pi/4)[sin 2t + 2 sin(tr - t) - sin(tr + t)].
double SlopeClosedForm(double t, double tr) {
  return kPi / 4 * (2 * std::cos(2 * t) - 2 * std::cos(tr - t) - std::cos(tr + t));
}

TEST(QCurve, WallFollowingEquilibriaMatchThePaper) {
  // theta_r = 0: q = (pi/4) sin t (2 cos t - 3) = 0 only at 0 (stable) and pi (unstable).
  const auto eq = FindEquilibria([](double t) { return Q(t, 0.0); });
  ASSERT_EQ(eq.size(), 2u);
  EXPECT_NEAR(eq[0].theta_rad, 0.0, kTolTheta_rad);
  EXPECT_TRUE(eq[0].stable);
  EXPECT_NEAR(eq[0].slope, -kPi / 4, kTolSlope);
  EXPECT_NEAR(eq[1].theta_rad, kPi, kTolTheta_rad);
  EXPECT_FALSE(eq[1].stable);
  EXPECT_NEAR(eq[1].slope, 5 * kPi / 4, kTolSlope);
  const Basin b = BasinOfAttraction(eq, 0.0);
  EXPECT_NEAR(b.lower_rad, -kPi, kTolTheta_rad);
  EXPECT_NEAR(b.upper_rad, kPi, kTolTheta_rad);
}

TEST(QCurve, RetreatEquilibriaAndBasinMatchThePaper) {
  // theta_r = 3 pi / 2: q = (pi/4) cos t (2 sin t - 1): pi/2 and 3pi/2 stable,
  // pi/6 and 5pi/6 unstable, basin of 3pi/2 is (5pi/6, 13pi/6).
  const double tr = 3 * kPi / 2;
  const auto eq = FindEquilibria([&](double t) { return Q(t, tr); });
  ASSERT_EQ(eq.size(), 4u);
  const double expect[4] = {kPi / 6, kPi / 2, 5 * kPi / 6, 3 * kPi / 2};
  const bool stable[4] = {false, true, false, true};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(eq[k].theta_rad, expect[k], kTolTheta_rad) << k;
    EXPECT_EQ(eq[k].stable, stable[k]) << k;
    EXPECT_NEAR(eq[k].slope, SlopeClosedForm(expect[k], tr), kTolSlope) << k;
  }
  const Basin b = BasinOfAttraction(eq, tr);
  EXPECT_NEAR(b.lower_rad, 5 * kPi / 6, kTolTheta_rad);
  EXPECT_NEAR(b.upper_rad, 13 * kPi / 6, kTolTheta_rad);
}

TEST(QCurve, EquilibriaOfAGenericReferenceAreTheClosedFormRoots) {
  // For any theta_r the reference itself is a stable equilibrium and every found
  // root zeroes the closed form.
  for (double tr : {0.4, 1.2, 2.9, 4.0, 5.5}) {
    const auto eq = FindEquilibria([&](double t) { return Q(t, tr); });
    bool found_ref = false;
    for (const auto& e : eq) {
      EXPECT_NEAR(kPi / 4 * (std::sin(2 * e.theta_rad) + 2 * std::sin(tr - e.theta_rad) -
                             std::sin(tr + e.theta_rad)),
                  0.0, 1e-12);
      EXPECT_EQ(e.stable, SlopeClosedForm(e.theta_rad, tr) < 0);
      if (std::abs(std::remainder(e.theta_rad - tr, 2 * kPi)) < 1e-9) found_ref = e.stable;
    }
    EXPECT_TRUE(found_ref) << "tr=" << tr;
    EXPECT_NO_THROW(BasinOfAttraction(eq, tr));
  }
}

TEST(QCurve, FindEquilibriaIgnoresJumpsAndHandlesExactZeros) {
  // A square wave changes sign at pi and 2pi without a zero: no equilibria.
  EXPECT_TRUE(FindEquilibria([](double t) { return t < kPi ? 1.0 : -1.0; }).empty());
  // sin(3t) has exact zeros on scan points (0, pi/3, ...), each reported once.
  const auto eq = FindEquilibria([](double t) { return std::sin(3 * t); }, 360);
  ASSERT_EQ(eq.size(), 6u);
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(eq[k].theta_rad, k * kPi / 3, 1e-12);
    EXPECT_EQ(eq[k].stable, k % 2 == 1);
  }
  EXPECT_THROW(FindEquilibria([](double t) { return t; }, 4), std::invalid_argument);
}

TEST(QCurve, BasinRequiresAStableReference) {
  const auto eq = FindEquilibria([](double t) { return Q(t, 0.0); });
  EXPECT_THROW(BasinOfAttraction(eq, kPi), std::invalid_argument);  // unstable
  EXPECT_THROW(BasinOfAttraction(eq, 1.0), std::invalid_argument);  // not an equilibrium
  // No unstable equilibrium: the whole circle.
  const Basin b = BasinOfAttraction({{0.5, -1.0, true}}, 0.5);
  EXPECT_NEAR(b.lower_rad, 0.5 - kPi, 1e-15);
  EXPECT_NEAR(b.upper_rad, 0.5 + kPi, 1e-15);
}

TEST(MaskFromRanges, RangesIncludingWrapAndFullCircle) {
  const BearingGrid grid(80);  // samples at 2.25 deg + 4.5 deg k
  const auto m = MaskFromRanges(grid, {{0.0, 40 * kDeg}, {350 * kDeg, 10 * kDeg}});
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double a = grid.alpha_rad(i) / kDeg;
    const bool in = a <= 40.0 || a >= 350.0;
    EXPECT_EQ(m[i], in ? 1 : 0) << "alpha_deg=" << a;
  }
  const auto full = MaskFromRanges(grid, {{-1.0, -1.0 + 2 * kPi}});
  for (auto v : full) EXPECT_EQ(v, 1);
  EXPECT_THROW(MaskFromRanges(grid, {{0.0, std::nan("")}}), std::invalid_argument);
}

TEST(QCurve, PartialFlowSlopeAtZeroIsTheSectionThreeIntegral) {
  // Figure 4. With lambda present on 0:40 deg and 100:130 deg (and, by antipodal
  // symmetry, 180:220 and 280:310), delta = 1 on the first-quadrant piece where a and
  // a + 90 deg are both present. dq/dtheta at theta = theta_r = 0 is
  // -int_S sin^2(2a) da over the first-quadrant piece S (docs/control-2d.md), here as
  // the sum over its grid samples; the full circle gives -pi/4. The slope also
  // follows from central differences of QForSingleWall (step 1e-6).
  const BearingGrid grid(80);
  struct Case {
    std::vector<std::pair<double, double>> ranges;
  };
  const Case cases[] = {
      {{{0, 40 * kDeg}, {100 * kDeg, 130 * kDeg}}},
      {{{-40 * kDeg, 0}, {-130 * kDeg, -100 * kDeg}}},  // the mirror image
      {{{20 * kDeg, 70 * kDeg}, {110 * kDeg, 160 * kDeg}}},  // symmetric about 45 deg
  };
  for (const auto& c : cases) {
    const auto mask = MaskFromRanges(grid, c.ranges);
    std::vector<std::uint8_t> present(grid.size());
    for (std::size_t i = 0; i < grid.size(); ++i) {
      present[i] = mask[i] || mask[grid.antipode(i)];
    }
    double ref = 0.0;
    for (std::size_t i = 0; i < grid.size() / 4; ++i) {
      if (present[i] && present[grid.quarter(i)]) {
        ref -= grid.step_rad() * std::pow(std::sin(2 * grid.alpha_rad(i)), 2);
      }
    }
    const double slope = (Q(1e-6, 0.0, mask) - Q(-1e-6, 0.0, mask)) / 2e-6;
    EXPECT_NEAR(slope, ref, kTolSlope);
    EXPECT_LT(slope, 0.0);
    EXPECT_GT(slope, -kPi / 4) << "less flow, slower convergence than the full circle";
    // Still almost globally stable: 0 stable and one unstable point, nothing else.
    // At theta = pi, q = -int delta (-2 sin^2 a)(-sin a cos a) da = int_S sin 4a da
    // over the first-quadrant piece S (sum of the four quarter-turn images): zero only if S is symmetric about 45 deg, so
    // the unstable point sits at pi only then (the paper's "unstable point at 180
    // deg" holds for such masks). Check the unstable root against an independent
    // sum of eq (7) restricted to delta.
    const auto eq = FindEquilibria([&](double t) { return Q(t, 0.0, mask); });
    ASSERT_EQ(eq.size(), 2u);
    EXPECT_NEAR(eq[0].theta_rad, 0.0, kTolTheta_rad);
    EXPECT_TRUE(eq[0].stable);
    EXPECT_FALSE(eq[1].stable);
    double q_at_root = 0.0, int_sin4a = 0.0;
    for (std::size_t i = 0; i < grid.size(); ++i) {
      if (!(present[i] && present[grid.quarter(i)])) continue;
      const double a = grid.alpha_rad(i), t = eq[1].theta_rad;
      q_at_root -= grid.step_rad() * (std::sin(a) * std::sin(a + t) - std::pow(std::sin(a), 2)) *
                   std::sin(a) * std::cos(a + t);
      if (i < grid.size() / 4) int_sin4a += grid.step_rad() * std::sin(4 * a);
    }
    EXPECT_NEAR(q_at_root, 0.0, 1e-12);
    EXPECT_NEAR(Q(kPi, 0.0, mask), int_sin4a, 1e-12);
    if (std::abs(int_sin4a) < 1e-12) {
      EXPECT_NEAR(eq[1].theta_rad, kPi, kTolTheta_rad);
    } else {
      EXPECT_GT(std::abs(eq[1].theta_rad - kPi), 0.01);
    }
  }
  const double full = (Q(1e-6, 0.0) - Q(-1e-6, 0.0)) / 2e-6;
  EXPECT_NEAR(full, -kPi / 4, kTolSlope);
}

TEST(QCurve, CostIsZeroAtTheReferenceAndQIsItsNegativeSlope) {
  const BearingGrid grid(80);
  const auto mask = MaskFromRanges(grid, {{0, 40 * kDeg}, {100 * kDeg, 130 * kDeg}});
  for (double tr : {0.0, 3 * kPi / 2}) {
    EXPECT_NEAR(CostForSingleWall(grid, tr, tr, mask), 0.0, 1e-15);
    for (double t : {0.5, 2.0, 4.0}) {
      const double fd = (CostForSingleWall(grid, t + 1e-5, tr, mask) -
                         CostForSingleWall(grid, t - 1e-5, tr, mask)) / 2e-5;
      EXPECT_NEAR(QForSingleWall(grid, t, tr, mask), -fd, 1e-9);
      EXPECT_GT(CostForSingleWall(grid, t, tr, mask), 0.0);
    }
  }
  EXPECT_THROW(QForSingleWall(grid, 0.0, 0.0, std::vector<std::uint8_t>(79, 1)),
               std::invalid_argument);
}


TEST(QCurve, PartialMaskClosedFormFromPieceMoments) {
  // Summing eq (7) over the four quarter-turn images of the usable first-quadrant
  // piece S cancels the second harmonics and quadruples harmonics 0 and 4
  // (docs/control-2d.md):
  //   q = |S| [sin(2t)/2 + sin(tr - t) - sin(tr + t)/2]
  //       + [Is cos 2t + Ic sin 2t]/2 - [Is cos(tr + t) + Ic sin(tr + t)]/2
  // with Is, Ic the moments of sin 4a, cos 4a over S. On the grid S is a set of
  // samples and the identity holds sample by sample, so the moments are grid sums.
  const BearingGrid grid(80);
  std::mt19937 rng(17);
  std::bernoulli_distribution b(0.5);
  std::uniform_real_distribution<double> ang(0.0, 2 * kPi);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<std::uint8_t> mask(grid.size());
    for (auto& m : mask) m = b(rng) ? 1 : 0;
    double len = 0, is = 0, ic = 0;
    for (std::size_t i = 0; i < grid.size() / 4; ++i) {
      auto present = [&](std::size_t k) { return mask[k] || mask[grid.antipode(k)]; };
      if (!(present(i) && present(grid.quarter(i)))) continue;
      const double a = grid.alpha_rad(i);
      len += grid.step_rad();
      is += grid.step_rad() * std::sin(4 * a);
      ic += grid.step_rad() * std::cos(4 * a);
    }
    const double tr = ang(rng), t = ang(rng);
    const double ref = len * (0.5 * std::sin(2 * t) + std::sin(tr - t) - 0.5 * std::sin(tr + t)) +
                       0.5 * (is * std::cos(2 * t) + ic * std::sin(2 * t)) -
                       0.5 * (is * std::cos(tr + t) + ic * std::sin(tr + t));
    EXPECT_NEAR(QForSingleWall(grid, t, tr, mask), ref, 1e-12) << "trial " << trial;
  }
}

}  // namespace
}  // namespace wallflow::control
