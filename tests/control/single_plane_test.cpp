// The single plane of Section 5: the paper's frames against the project's, the band
// quadrature, kappa, mu3, the shift identity, q = -dE/dtheta and the slope at theta_r,
// each as closed form vs grid quadrature vs finite differences.
#include "control/single_plane.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <vector>

#include "control/wall_follower_3d.h"

namespace wallflow::control {
namespace {

// Headings and tilts spread over the circle, off the symmetric points on purpose and
// on them (0, pi/2, pi) as edge cases.
const std::vector<double> kThetas = {0.0, 0.3, kPi / 2, 2.0, kPi, 3.7, 4.9, 6.0};
const std::vector<double> kPsis = {0.0, 0.4, -0.9, 1.3};

// The paper's flow, literally: gamma_V = (cos a cos b, -sin a cos b, sin b),
// R_WV = R_y(psi) R_z(theta), plane X_W = d, phi = (1/d)(R_WV g . e_x) v (e_x x g) x g.
Eigen::Vector3d PaperFlow(double a_p, double b, double theta_p, double psi_p, double d, double v) {
  const Eigen::Vector3d g(std::cos(a_p) * std::cos(b), -std::sin(a_p) * std::cos(b), std::sin(b));
  Eigen::Matrix3d Ry, Rz;
  Ry << std::cos(psi_p), 0, std::sin(psi_p), 0, 1, 0, -std::sin(psi_p), 0, std::cos(psi_p);
  Rz << std::cos(theta_p), -std::sin(theta_p), 0, std::sin(theta_p), std::cos(theta_p), 0, 0, 0, 1;
  const double phi_d = (Ry * Rz * g).x() / d;
  if (phi_d <= 0) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX();
  return phi_d * v * ex.cross(g).cross(g);
}

// The paper's printed kappa (components in V), at the paper's angles.
Eigen::Vector3d PaperKappa(double a_p, double theta_p, double psi_p, double mu) {
  const double k = 2 * mu / 3, c = std::cos(psi_p) * std::cos(a_p - theta_p);
  return {k * c * (std::cos(2 * a_p) - 2), k * (-2 * std::sin(a_p) * std::cos(a_p)) * c,
          k * std::cos(a_p) * std::sin(psi_p)};
}

TEST(PaperMapping, FlowOfThePaperEqualsTheProjectsOnEveryRay) {
  // Same vectors from two independent formulas; only rounding differs.
  constexpr double kTol = 1e-14;
  const SphereGrid grid(16, 8);
  const double d = 2.5, v = 1.7;
  for (double theta_p : {-kPi / 2, 0.0, 0.8, 2.9}) {
    for (double psi : kPsis) {
      const SphereFlow f = PlaneSphereFlow(grid, PlaneNormal_S(ThetaFromPaper(theta_p), PsiFromPaper(psi)), d,
                                           Eigen::Vector3d(v, 0, 0));
      for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
        for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
          const double a_p = -grid.alpha_rad(i);  // inverse of AzimuthFromPaper
          ASSERT_DOUBLE_EQ(AzimuthFromPaper(a_p), grid.alpha_rad(i));
          const Eigen::Vector3d ref = PaperFlow(a_p, grid.beta_rad(j), theta_p, psi, d, v);
          EXPECT_LT((f.flow_B[grid.index(i, j)] - ref).norm(), kTol)
              << "theta_p=" << theta_p << " psi=" << psi << " i=" << i << " j=" << j;
        }
      }
    }
  }
}

TEST(PaperMapping, PrintedKappaEqualsTheProjectsClosedForm) {
  constexpr double kTol = 1e-14;  // two trigonometric formulas of O(1) values
  for (double a_p = -3.0; a_p < 3.2; a_p += 0.37) {
    for (double theta_p : {-kPi / 2, 0.0, 1.1, 2.5}) {
      for (double psi : kPsis) {
        const Eigen::Vector3d ours = SinglePlaneKappa(AzimuthFromPaper(a_p), ThetaFromPaper(theta_p), psi, 0.8);
        EXPECT_LT((ours - PaperKappa(a_p, theta_p, psi, 0.8)).norm(), kTol) << a_p << " " << theta_p;
      }
    }
  }
  EXPECT_DOUBLE_EQ(ThetaToPaper(ThetaFromPaper(0.7)), 0.7);
}

TEST(BandQuadrature, ExactForCosTimesPolynomialInSin) {
  // int_{-pi/2}^{pi/2} cos b sin^k b db = int_{-1}^{1} x^k dx = 2/(k+1) (k even), 0 (odd).
  // Fejer's first rule is exact to degree n-1; rounding of n terms remains.
  constexpr double kTol = 1e-13;
  for (std::size_t n : {3u, 8u, 17u, 32u}) {
    const SphereGrid grid(4, n);
    const std::vector<double> w = BandQuadratureWeights(grid);
    for (double wj : w) EXPECT_GT(wj, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
      double s = 0;
      for (std::size_t j = 0; j < n; ++j) {
        const double b = grid.beta_rad(j);
        s += w[j] * std::cos(b) * std::pow(std::sin(b), static_cast<double>(k));
      }
      const double exact = k % 2 == 0 ? 2.0 / static_cast<double>(k + 1) : 0.0;
      EXPECT_NEAR(s, exact, kTol) << "n=" << n << " k=" << k;
    }
  }
}

TEST(SinglePlane, KappaOnTheGridMatchesClosedForm) {
  // The band integrand of one plane is cos b times a quadratic in sin b, integrated
  // exactly by the band rule: only rounding of 32 terms of O(mu) remains.
  constexpr double kTol = 1e-13;
  const SphereGrid grid(64, 32);
  const double d = 0.7, v = 1.3, mu = v / d;
  for (double theta : kThetas) {
    for (double psi : kPsis) {
      const SphereFlow f = PlaneSphereFlow(grid, PlaneNormal_S(theta, psi), d, Eigen::Vector3d(v, 0, 0));
      const SphereKappa k = ComputeKappa(f, BandQuadratureWeights(grid));
      ASSERT_EQ(k.usable_count, grid.n_azimuth());
      for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
        EXPECT_LT((k.kappa_S[i] - SinglePlaneKappa(grid.alpha_rad(i), theta, psi, mu)).norm(), kTol)
            << "theta=" << theta << " psi=" << psi << " i=" << i;
      }
      // mu3 = 2 mu / 3 from the paper's Fourier formula; the fit recovers theta, psi.
      EXPECT_NEAR(k.mu3_per_s, 2 * mu / 3, kTol);
      EXPECT_NEAR(k.psi_fit_rad, psi, 1e-12);
      EXPECT_NEAR(WrapPi(k.theta_fit_rad - theta), 0.0, 1e-12);
    }
  }
}

TEST(SinglePlane, KappaIsOddUnderTheAntipodeForAnyFlow) {
  // kappa(a + pi) = -kappa(a) holds by construction (b -> -b in the band integral),
  // for any flow whatever: test it on a non-physical pseudo-random field.
  const SphereGrid grid(16, 9);
  SphereFlow f(16, 9);
  for (std::size_t s = 0; s < grid.size(); ++s) {
    const double x = static_cast<double>(s);
    f.flow_B[s] = Eigen::Vector3d(std::sin(1.3 * x), std::cos(0.7 * x * x), std::sin(x * 0.11 + 2));
  }
  const SphereKappa k = ComputeKappa(f, BandQuadratureWeights(grid));
  for (std::size_t i = 0; i < 16; ++i) {
    EXPECT_LT((k.kappa_S[i] + k.kappa_S[grid.antipode_azimuth(i)]).norm(), 1e-14);
  }
}

TEST(SinglePlane, ShiftIdentityClosedFormAgainstFiniteDifferences) {
  // Central difference with h = 1e-5 of a trigonometric function of amplitude <= 3:
  // truncation h^2/6 * 3 ~ 5e-11, rounding 1e-16 * 3 / h ~ 3e-11.
  constexpr double kH = 1e-5, kTol = 1e-9;
  for (double theta : kThetas) {
    for (double psi : kPsis) {
      for (double a = 0.05; a < kTwoPi; a += 0.21) {
        const Eigen::Vector2d fd =
            (SinglePlaneLambdaXY(a, theta + kH, psi) - SinglePlaneLambdaXY(a, theta - kH, psi)) / (2 * kH);
        const Eigen::Vector2d id =
            ShiftIdentityDiagonal(a).cwiseProduct(SinglePlaneLambdaXY(a + kPi / 2, theta, psi));
        EXPECT_LT((fd - id).norm(), kTol) << "theta=" << theta << " psi=" << psi << " a=" << a;
      }
    }
  }
}

TEST(SinglePlane, ShiftIdentityOnMeasuredFlowAgainstFiniteDifferences) {
  // lambda measured on the grid at theta +- h versus the identity applied to lambda
  // measured a quarter turn away at theta: FD truncation as above, plus the band
  // quadrature's rounding (1e-13) amplified by 1/h.
  constexpr double kH = 1e-5, kTol = 1e-7;
  const SphereGrid grid(64, 32);
  const std::vector<double> w = BandQuadratureWeights(grid);
  auto lambda = [&](double theta, double psi) {
    const SphereKappa k = ComputeKappa(PlaneSphereFlow(grid, PlaneNormal_S(theta, psi), 2.0,
                                                       Eigen::Vector3d(3.0, 0, 0)), w);
    std::vector<Eigen::Vector2d> l(grid.n_azimuth());
    for (std::size_t i = 0; i < l.size(); ++i) l[i] = k.kappa_S[i].head<2>() / k.mu3_per_s;
    return l;
  };
  for (double theta : {0.2, 1.9, 4.0}) {
    for (double psi : {0.0, 0.7}) {
      const auto lp = lambda(theta + kH, psi), lm = lambda(theta - kH, psi), l0 = lambda(theta, psi);
      for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
        const Eigen::Vector2d fd = (lp[i] - lm[i]) / (2 * kH);
        const Eigen::Vector2d id =
            ShiftIdentityDiagonal(grid.alpha_rad(i)).cwiseProduct(l0[grid.quarter_azimuth(i)]);
        EXPECT_LT((fd - id).norm(), kTol) << "theta=" << theta << " i=" << i;
      }
    }
  }
}

TEST(SinglePlane, QClosedFormQuadratureAndMinusDEdThetaAgree) {
  const SphereGrid grid(64, 32);
  // Grid vs closed form: every azimuth integrand is a trigonometric polynomial of
  // degree <= 6 < 64, summed exactly; only rounding remains.
  constexpr double kTolGrid = 1e-11;
  // -dE/dtheta by central differences, h = 1e-5, E of size <= 7 pi: ~1e-9.
  constexpr double kH = 1e-5, kTolFd = 2e-8;
  for (double theta : kThetas) {
    for (double psi : {0.0, 0.5, -1.1}) {
      for (double theta_r : {0.0, kPi, 0.6, 4.5}) {
        for (double psi_r : {0.0, 0.5}) {
          const double q_cf = SinglePlaneQ(theta, psi, theta_r, psi_r);
          const double q_grid = QForSinglePlane(grid, theta, psi, theta_r, psi_r);
          EXPECT_NEAR(q_grid, q_cf, kTolGrid) << theta << " " << psi << " " << theta_r << " " << psi_r;
          EXPECT_NEAR(CostForSinglePlane(grid, theta, psi, theta_r, psi_r),
                      SinglePlaneCost(theta, psi, theta_r, psi_r), kTolGrid);
          const double fd_grid = -(CostForSinglePlane(grid, theta + kH, psi, theta_r, psi_r) -
                                   CostForSinglePlane(grid, theta - kH, psi, theta_r, psi_r)) / (2 * kH);
          EXPECT_NEAR(q_grid, fd_grid, kTolFd) << theta << " " << psi << " " << theta_r;
          const double fd_cf = -(SinglePlaneCost(theta + kH, psi, theta_r, psi_r) -
                                 SinglePlaneCost(theta - kH, psi, theta_r, psi_r)) / (2 * kH);
          EXPECT_NEAR(q_cf, fd_cf, kTolFd);
          const double slope_fd = (SinglePlaneQ(theta + kH, psi, theta_r, psi_r) -
                                   SinglePlaneQ(theta - kH, psi, theta_r, psi_r)) / (2 * kH);
          EXPECT_NEAR(SinglePlaneQSlope(theta, psi, theta_r, psi_r), slope_fd, kTolFd);
        }
      }
    }
  }
}

TEST(SinglePlane, EveryReferenceIsLocallyStableWhenPsiRefMatches) {
  // q(theta_r) = 0 and dq/dtheta = pi cos^2 psi (2 cos 2 theta_r - 5) < 0: the slope is
  // at most -3 pi cos^2 psi.
  for (double theta_r = 0.0; theta_r < kTwoPi; theta_r += 0.1) {
    for (double psi : {0.0, 0.6, -1.2}) {
      const double c2 = std::cos(psi) * std::cos(psi);
      EXPECT_NEAR(SinglePlaneQ(theta_r, psi, theta_r, psi), 0.0, 1e-13);
      const double slope = SinglePlaneQSlope(theta_r, psi, theta_r, psi);
      EXPECT_NEAR(slope, kPi * c2 * (2 * std::cos(2 * theta_r) - 5), 1e-12);
      EXPECT_LE(slope, -3 * kPi * c2 + 1e-12);
    }
  }
  // The paper's printed wall-following result carried to 3D: theta_r = 0 gives
  // q = pi cos^2 psi sin(theta) (4 cos(theta) - 7): zeros only at 0 (stable), pi.
  for (double theta = 0.05; theta < kTwoPi; theta += 0.1) {
    EXPECT_NEAR(SinglePlaneQ(theta, 0.3, 0.0, 0.3),
                kPi * std::pow(std::cos(0.3), 2) * std::sin(theta) * (4 * std::cos(theta) - 7), 1e-12);
  }
}

TEST(SinglePlane, MaskedQCurveKeepsTheReferenceStableAndIsMinusTheMaskedGradient) {
  // A textureless patch over the front-left: q through the public qcurve function
  // with the mask is -dE/dtheta of the masked cost (central differences, as above)
  // and theta_r = 0 stays a zero with negative slope.
  const SphereGrid grid(64, 32);
  std::vector<std::uint8_t> valid(grid.size(), 1);
  for (std::size_t j = 16; j < 28; ++j) {
    for (std::size_t i = 2; i < 12; ++i) valid[grid.index(i, j)] = 0;
  }
  constexpr double kH = 1e-5, kTol = 2e-8;
  for (double theta : {0.4, 1.7, 3.0, 5.2}) {
    const double q = QForSinglePlane(grid, theta, 0.3, 0.0, 0.3, valid);
    const double fd = -(CostForSinglePlane(grid, theta + kH, 0.3, 0.0, 0.3, valid) -
                        CostForSinglePlane(grid, theta - kH, 0.3, 0.0, 0.3, valid)) / (2 * kH);
    EXPECT_NEAR(q, fd, kTol) << theta;
    EXPECT_NE(q, QForSinglePlane(grid, theta, 0.3, 0.0, 0.3)) << "the mask must change q";
  }
  EXPECT_NEAR(QForSinglePlane(grid, 0.0, 0.3, 0.0, 0.3, valid), 0.0, 1e-12);
  EXPECT_LT(QForSinglePlane(grid, 0.01, 0.3, 0.0, 0.3, valid), 0.0);
  EXPECT_GT(QForSinglePlane(grid, -0.01, 0.3, 0.0, 0.3, valid), 0.0);
  EXPECT_THROW(QForSinglePlane(grid, 0.0, 0.0, 0.0, 0.0, std::vector<std::uint8_t>(5, 1)),
               std::invalid_argument);
}

TEST(SinglePlane, RejectsBadInput) {
  const SphereGrid grid(8, 4);
  EXPECT_THROW(PlaneSphereFlow(grid, Eigen::Vector3d(0, 1, 0), 0.0, Eigen::Vector3d::UnitX()),
               std::invalid_argument);
  EXPECT_THROW(PlaneSphereFlow(grid, Eigen::Vector3d(0, 2, 0), 1.0, Eigen::Vector3d::UnitX()),
               std::invalid_argument);
  EXPECT_THROW(QForSinglePlane(grid, 0.0, kPi / 2, 0.0, 0.0), std::invalid_argument);
}

TEST(AnalyticScene3D, PlaneAndSinusoidRangesLieOnTheSurfaces) {
  AnalyticScene3D scene;
  scene.planes.push_back({Eigen::Vector3d(0, 1, 0), 2.0});  // wall y = 2
  const Eigen::Vector3d p(0.3, 0.5, 1.0);
  const Eigen::Vector3d g = Eigen::Vector3d(1, 1, 0.2).normalized();
  EXPECT_NEAR(scene.Range(p, g), 1.5 / g.y(), 1e-14);
  EXPECT_TRUE(std::isinf(scene.Range(p, -g)));
  EXPECT_NEAR(scene.Clearance(p), 1.5, 1e-15);

  scene.planes.clear();
  scene.sinusoid = true;
  scene.sinusoid_z0_m = -1.0;
  scene.sinusoid_amplitude_m = 0.4;
  scene.sinusoid_wavelength_m = 5.0;
  for (double az = 0.1; az < kTwoPi; az += 0.7) {
    for (double el : {-1.4, -0.6, -0.2, -0.05}) {
      const Eigen::Vector3d ray = RayFromAzimuthElevation(az, el);
      const double r = scene.Range(p, ray);
      ASSERT_TRUE(std::isfinite(r)) << az << " " << el;
      const Eigen::Vector3d hit = p + r * ray;
      // The stepping stops within 1e-9 m of the surface, from above.
      EXPECT_NEAR(hit.z(), scene.GroundHeight(hit.x()), 1e-8);
      // No earlier crossing: the ray stays above the ground on a fine scan before r.
      for (double t = 0; t < r; t += r / 2000) {
        const Eigen::Vector3d x = p + t * ray;
        EXPECT_GT(x.z() - scene.GroundHeight(x.x()), -1e-9) << "az=" << az << " el=" << el;
      }
    }
  }
  EXPECT_TRUE(std::isinf(scene.Range(p, Eigen::Vector3d(0.6, 0, 0.8))));
  EXPECT_NEAR(scene.Clearance(p), 1.0 - scene.GroundHeight(0.3), 1e-15);
}

}  // namespace
}  // namespace wallflow::control
