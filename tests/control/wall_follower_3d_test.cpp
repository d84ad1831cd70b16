// The 3D wall follower: missing samples (the Section 3 analogue), its command logic,
// and closed-loop convergence on the ideal analytic sensor.
#include "control/wall_follower_3d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "control/single_plane.h"
#include "control/terrain_follower.h"

namespace wallflow::control {
namespace {

// Invalidates a patch of the sphere (a textureless region): azimuths [a0, a1) x
// elevations [b0, b1), both in radians.
void MaskPatch(SphereFlow& f, double a0, double a1, double b0, double b1) {
  for (std::size_t j = 0; j < f.grid.n_elevation(); ++j) {
    for (std::size_t i = 0; i < f.grid.n_azimuth(); ++i) {
      const double a = f.grid.alpha_rad(i), b = f.grid.beta_rad(j);
      if (a >= a0 && a < a1 && b >= b0 && b < b1) f.valid[f.grid.index(i, j)] = 0;
    }
  }
}

SphereKappa MaskedKappa(const SphereGrid& grid, double theta, double psi) {
  SphereFlow f = PlaneSphereFlow(grid, PlaneNormal_S(theta, psi), 1.5, Eigen::Vector3d(2.0, 0, 0));
  MaskPatch(f, 0.3, 0.9, 0.2, 0.6);   // a patch up-front-left
  MaskPatch(f, 4.0, 4.3, -1.6, -1.0);  // a patch low behind-right
  return ComputeKappa(f, BandQuadratureWeights(grid));
}

TEST(WallFollower3D, UsableSetIsClosedUnderQuarterTurnsAndExcludesMaskedBands) {
  const SphereGrid grid(64, 32);
  const SphereKappa k = MaskedKappa(grid, 0.4, 0.2);
  ASSERT_GT(k.usable_count, 0u);
  ASSERT_LT(k.usable_count, grid.n_azimuth());
  for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
    EXPECT_EQ(k.usable[i], k.usable[grid.quarter_azimuth(i)]) << i;
    const double a = grid.alpha_rad(i);
    // Azimuths well inside a patch hold masked samples in their band: out.
    if ((a > 0.3 + 0.1 && a < 0.9 - 0.1) || (a > 4.0 + 0.05 && a < 4.3 - 0.05)) {
      EXPECT_EQ(k.usable[i], 0) << "azimuth " << a << " has a masked sample in its band";
    }
  }
}

TEST(WallFollower3D, MaskedFitAndMuAreExactForOnePlane) {
  // The fit basis holds one plane's kappa exactly: only rounding of the normal equations.
  constexpr double kTol = 1e-12;
  const SphereGrid grid(64, 32);
  for (double theta : {0.1, 2.0, 5.0}) {
    for (double psi : {0.0, -0.7}) {
      const SphereKappa k = MaskedKappa(grid, theta, psi);
      EXPECT_NEAR(k.mu3_per_s, 2.0 * (2.0 / 1.5) / 3.0, kTol);
      EXPECT_NEAR(k.psi_fit_rad, psi, kTol);
      EXPECT_NEAR(WrapPi(k.theta_fit_rad - theta), 0.0, kTol);
    }
  }
}

TEST(WallFollower3D, MaskedQIsMinusTheGradientOfTheMaskedCost) {
  // On a usable set closed under quarter turns the identity holds sample by sample, so
  // q = -dE_U/dtheta exactly; central differences (h = 1e-5) leave ~1e-9.
  constexpr double kH = 1e-5, kTol = 2e-8;
  const SphereGrid grid(64, 32);
  for (double theta : {0.0, 0.7, 2.2, 3.5, 5.5}) {
    for (double psi : {0.0, 0.5}) {
      for (double theta_r : {0.0, kPi, 1.0}) {
        const double q = EvaluateReference3D(grid, MaskedKappa(grid, theta, psi), theta_r, psi).q;
        const double ep = EvaluateReference3D(grid, MaskedKappa(grid, theta + kH, psi), theta_r, psi).cost;
        const double em = EvaluateReference3D(grid, MaskedKappa(grid, theta - kH, psi), theta_r, psi).cost;
        EXPECT_NEAR(q, -(ep - em) / (2 * kH), kTol) << theta << " " << psi << " " << theta_r;
      }
      // theta_r stays an equilibrium with negative slope under the mask.
      const double q0 = EvaluateReference3D(grid, MaskedKappa(grid, theta, psi), theta, psi).q;
      EXPECT_NEAR(q0, 0.0, 1e-12);
      const double slope = (EvaluateReference3D(grid, MaskedKappa(grid, theta + kH, psi), theta, psi).q -
                            EvaluateReference3D(grid, MaskedKappa(grid, theta - kH, psi), theta, psi).q) /
                           (2 * kH);
      EXPECT_LT(slope, -1.0) << theta;
    }
  }
}

TEST(WallFollower3D, CommandChoosesTheSideAndTheApproachDirection) {
  const SphereGrid grid(32, 16);
  WallFollower3DParams p;
  p.mu_ref_per_s = 1.0;  // desired 1 m at 1 m/s
  const WallFollower3D follower(grid, p);
  // Parallel, plane on the left, 2 m away (too far): theta_r in (0, pi/2), turn left (q > 0).
  Command3D c = follower.Update(PlaneSphereFlow(grid, PlaneNormal_S(0.0, 0.2), 2.0, Eigen::Vector3d::UnitX()));
  ASSERT_TRUE(c.flow_available);
  EXPECT_EQ(c.side, PlaneSide::kLeft);
  EXPECT_NEAR(c.mu_per_s, 0.5, 1e-12);
  EXPECT_NEAR(c.mu_in_plane_per_s, 0.5 * std::cos(0.2), 1e-12);  // kInPlane: v cos(psi) / d
  EXPECT_NEAR(c.theta_ref_rad, std::atan(1.0 - 0.5 * std::cos(0.2)), 1e-12);
  EXPECT_GT(c.q, 0.0);
  EXPECT_NEAR(c.psi_ref_rad, 0.2, 1e-12);
  // Plane on the right, 0.5 m (too near): theta_r = pi - atan(-1) > pi, turn left (away).
  c = follower.Update(PlaneSphereFlow(grid, PlaneNormal_S(kPi, 0.0), 0.5, Eigen::Vector3d::UnitX()));
  EXPECT_EQ(c.side, PlaneSide::kRight);
  EXPECT_NEAR(c.theta_ref_rad, kPi + std::atan(1.0), 1e-12);
  EXPECT_GT(c.rate_rad_per_s, 0.0);
  // No flow at all: no command.
  c = follower.Update(SphereFlow(32, 16));
  EXPECT_FALSE(c.flow_available);
  EXPECT_EQ(c.rate_rad_per_s, 0.0);
}

TEST(WallFollower3D, RejectsBadParametersAndGrids) {
  const SphereGrid grid(32, 16);
  WallFollower3DParams p;
  p.gain_k_s = -1;
  EXPECT_THROW(WallFollower3D(grid, p), std::invalid_argument);
  p = {};
  p.psi_ref_rad = 2.0;
  EXPECT_THROW(WallFollower3D(grid, p), std::invalid_argument);
  const WallFollower3D follower(grid, {});
  EXPECT_THROW(follower.Update(SphereFlow(16, 16)), std::invalid_argument);
  SphereFlow bad(32, 16);
  bad.flow_B[3].x() = std::nan("");
  EXPECT_THROW(follower.Update(bad), std::invalid_argument);
}

TEST(WallFollower3D, ClosedLoopTurnsParallelFromAHeadOnStart) {
  // One short flight (the sweep over headings and tilts is in closed_loop_3d_slow_test):
  // straight at a vertical plane 2 m away, desired 1 m; after 15 s parallel at 1 m.
  AnalyticScene3D scene;
  scene.planes.push_back({Eigen::Vector3d(0, 1, 0), 2.0});
  FlightOptions3D o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = 15.0;
  o.dt_s = 0.04;
  o.wall.steering_gain_per_s = 0.5;
  const FlightLog3D log = FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d::Zero(), 1.4, 0.0}, o);
  ASSERT_FALSE(log.collided);
  EXPECT_LT(std::abs(std::sin(log.samples.back().state.yaw_rad)), 0.02);
  EXPECT_NEAR(log.samples.back().clearance_m, 1.0, 0.03);
}

// ---- The windowed band |b| < B (docs/paper-3d.md Section 7b) ----

constexpr double kDeg = kPi / 180.0;

TEST(BandWindow, RuleIsExactForCosTimesCubicInSinAndPositive) {
  // int_{-B}^{B} cos b sin^k b db = int_{-X}^{X} x^k dx, X = sin B: the rule's four
  // moment constraints, so only rounding remains.
  constexpr double kTol = 1e-13;
  const SphereGrid grid(64, 32);
  for (double hw : {20 * kDeg, 30 * kDeg, 45 * kDeg, 60 * kDeg, 80 * kDeg}) {
    const std::vector<double> w = BandQuadratureWeights(grid, hw);
    const double B = BandEdgeRad(grid, hw), X = std::sin(B);
    EXPECT_LE(B, hw + 0.5 * grid.elevation_step_rad());
    EXPECT_GT(B, hw - 0.5 * grid.elevation_step_rad());
    for (int k = 0; k <= 3; ++k) {
      double sum = 0;
      for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
        const double b = grid.beta_rad(j);
        sum += w[j] * std::cos(b) * std::pow(std::sin(b), k);
      }
      const double exact = (std::pow(X, k + 1) - std::pow(-X, k + 1)) / (k + 1);
      EXPECT_NEAR(sum, exact, kTol) << "hw=" << hw << " k=" << k;
    }
    for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
      if (std::abs(grid.beta_rad(j)) < B) {
        EXPECT_GT(w[j], 0.0) << "hw=" << hw << " j=" << j;
      } else {
        EXPECT_EQ(w[j], 0.0) << "hw=" << hw << " j=" << j;
      }
    }
  }
  EXPECT_EQ(BandQuadratureWeights(grid, kPi / 2), BandQuadratureWeights(grid));
  EXPECT_THROW(BandQuadratureWeights(grid, 0.0), std::invalid_argument);
  EXPECT_THROW(BandQuadratureWeights(grid, 2.0), std::invalid_argument);
  EXPECT_THROW(BandQuadratureWeights(grid, 0.1), std::invalid_argument);  // 2 of 32 rows
  EXPECT_THROW(WallFollower3D(grid, [] {
                 WallFollower3DParams p;
                 p.band_half_width_rad = -0.3;
                 return p;
               }()),
               std::invalid_argument);
}

TEST(BandWindow, KappaMuFitAndShiftIdentityAreExactForOnePlane) {
  // One plane's band integrand is cos b times a quadratic in sin b, which the window
  // rule integrates exactly; so kappa equals the windowed closed form
  // mu (c s3 sin(a+theta)(cos 2a - m), c s3 sin(a+theta) sin 2a, s j cos a) to rounding,
  // and the controller's mu, mu_xy and fitted angles are the plane's.
  constexpr double kTol = 1e-11;
  const SphereGrid grid(64, 32);
  const double d = 1.3, v = 1.7, mu = v / d;
  for (double hw : {30 * kDeg, 45 * kDeg, 60 * kDeg}) {
    WallFollower3DParams p;
    p.band_half_width_rad = hw;
    const WallFollower3D law(grid, p);
    const BandShape sh = BandShapeForEdge(BandEdgeRad(grid, hw));
    // The shape against its definition by integrals (closed forms in X = sin B).
    const double X = std::sin(BandEdgeRad(grid, hw));
    const double I1 = 2 * X, I3 = 2 * X - 2 * X * X * X / 3;
    EXPECT_NEAR(sh.s3, I3 / 2, 1e-15);
    EXPECT_NEAR(sh.m, 2 * I1 / I3 - 1, 1e-15);
    EXPECT_GT(sh.m, 1.0);
    for (double theta : {0.0, 0.7, 2.0, -1.1}) {
      for (double psi : {0.0, 0.35, -0.6}) {
        const SphereFlow f = PlaneSphereFlow(grid, PlaneNormal_S(theta, psi), d, Eigen::Vector3d(v, 0, 0));
        const SphereKappa k = ComputeKappa(f, law.band_weights(), BandEdgeRad(grid, hw));
        for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
          const double a = grid.alpha_rad(i);
          const double c = std::cos(psi) * std::sin(a + theta);
          const Eigen::Vector3d want = mu * Eigen::Vector3d(c * sh.s3 * (std::cos(2 * a) - sh.m),
                                                            c * sh.s3 * std::sin(2 * a),
                                                            std::sin(psi) * sh.j * std::cos(a));
          EXPECT_LT((k.kappa_S[i] - want).norm(), kTol) << hw << " " << theta << " " << psi << " " << i;
        }
        const Command3D cmd = law.Update(f);
        EXPECT_NEAR(cmd.mu_per_s, mu, kTol);
        EXPECT_NEAR(cmd.mu_in_plane_per_s, mu * std::cos(psi), kTol);
        EXPECT_NEAR(WrapPi(cmd.theta_fit_rad - theta), 0.0, kTol);
        EXPECT_NEAR(cmd.psi_fit_rad, psi, kTol);
        // Shift identity on the window: d lambda_xy/d theta by central differences of the
        // measured pattern against diag((m - cos 2a)/(m + cos 2a), -1) lambda_xy(a + pi/2).
        constexpr double kH = 1e-5, kFdTol = 1e-8;  // O(h^2) truncation plus rounding / h
        auto lam = [&](double th, std::size_t i) -> Eigen::Vector2d {
          const SphereKappa kk = ComputeKappa(
              PlaneSphereFlow(grid, PlaneNormal_S(th, psi), d, Eigen::Vector3d(v, 0, 0)),
              law.band_weights(), BandEdgeRad(grid, hw));
          return kk.kappa_S[i].head<2>() / kk.mu3_per_s;
        };
        for (std::size_t i : {std::size_t{3}, std::size_t{17}, std::size_t{40}}) {
          const Eigen::Vector2d fd = (lam(theta + kH, i) - lam(theta - kH, i)) / (2 * kH);
          const Eigen::Vector2d id = ShiftIdentityDiagonal(grid.alpha_rad(i), sh.m)
                                         .cwiseProduct(lam(theta, grid.quarter_azimuth(i)));
          EXPECT_LT((fd - id).norm(), kFdTol) << hw << " " << theta << " " << psi << " " << i;
        }
      }
    }
  }
}

TEST(BandWindow, QIsMinusTheGradientOfTheCostAndEveryReferenceIsStable) {
  // q = -dE/dtheta by central differences of the sampled windowed cost; at the matched
  // psi_r, q(theta_r) = 0 and dq/dtheta = -int |d lambda/d theta|^2 < 0.
  constexpr double kH = 1e-5, kTol = 2e-8;
  const SphereGrid grid(64, 32);
  const double psi = 0.3;
  for (double hw : {30 * kDeg, 45 * kDeg}) {
    const double edge = BandEdgeRad(grid, hw);
    const std::vector<double> w = BandQuadratureWeights(grid, hw);
    auto kappa = [&](double th) {
      return ComputeKappa(PlaneSphereFlow(grid, PlaneNormal_S(th, psi), 1.0, Eigen::Vector3d::UnitX()),
                          w, edge);
    };
    for (double theta_r : {0.0, 0.5, kPi, 4.0}) {
      for (double theta : {-0.4, 0.3, 1.9, 3.5}) {
        const double q = EvaluateReference3D(grid, kappa(theta), theta_r, psi).q;
        const double dE = (EvaluateReference3D(grid, kappa(theta + kH), theta_r, psi).cost -
                           EvaluateReference3D(grid, kappa(theta - kH), theta_r, psi).cost) /
                          (2 * kH);
        EXPECT_NEAR(q, -dE, kTol) << hw << " " << theta_r << " " << theta;
      }
      EXPECT_NEAR(EvaluateReference3D(grid, kappa(theta_r), theta_r, psi).q, 0.0, 1e-12);
      const double slope = (EvaluateReference3D(grid, kappa(theta_r + kH), theta_r, psi).q -
                            EvaluateReference3D(grid, kappa(theta_r - kH), theta_r, psi).q) /
                           (2 * kH);
      EXPECT_LT(slope, -0.1) << hw << " " << theta_r;
    }
  }
}

}  // namespace
}  // namespace wallflow::control
