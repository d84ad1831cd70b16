// Terrain following: the construction about the pitch axis, its frame, its identity
// checked by physically pitching the vehicle, the resampler, and closed-loop clearance
// over analytic grounds (a plane, a slope, a sinusoid) and beside a wall.
#include "control/terrain_follower.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "control/single_plane.h"
#include "tests/control/wall_ground_spans.h"

namespace wallflow::control {
namespace {

AnalyticScene3D FlatGround() {
  AnalyticScene3D s;
  s.planes.push_back({Eigen::Vector3d(0, 0, -1), 0.0});  // z = 0, free space above
  return s;
}

TEST(PitchFrame, IsARotationWithTheVelocityOnXAndThePitchAxisOnZ) {
  const Eigen::Matrix3d R_BP = PitchFrame_R_BP();
  EXPECT_LT((R_BP.transpose() * R_BP - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_NEAR(R_BP.determinant(), 1.0, 1e-15);
  EXPECT_EQ(R_BP.col(0), Eigen::Vector3d::UnitX());
  EXPECT_EQ(R_BP.col(2), Eigen::Vector3d::UnitY());
}

TEST(TerrainFollower, GroundBelowIsTheSinglePlaneAtMinusPitch) {
  // Exact flow, exact band rule, exact fit: the fitted P-frame plane is theta_P = -pitch,
  // psi_P = 0 and mu = v / h (1.5 mu3), to rounding.
  constexpr double kTol = 1e-12;
  const SphereGrid grid(64, 32);
  const Eigen::Matrix3d R_BP = PitchFrame_R_BP();
  const double h = 1.7, v = 2.0;
  for (double pitch : {-0.6, -0.1, 0.0, 0.3, 0.9}) {
    const Vehicle3DState s{Eigen::Vector3d(0, 0, h), 0.4, pitch};
    const SphereFlow f = SampleSphereFlow(grid, Vehicle3D::Orientation_WB(s) * R_BP, s.p_W,
                                          Eigen::Vector3d(v, 0, 0), FlatGround());
    const SphereKappa k = ComputeKappa(f, BandQuadratureWeights(grid));
    EXPECT_NEAR(WrapPi(k.theta_fit_rad + pitch), 0.0, kTol) << pitch;
    EXPECT_NEAR(k.psi_fit_rad, 0.0, kTol);
    EXPECT_NEAR(1.5 * k.mu3_per_s, v / h, kTol);
  }
}

TEST(TerrainFollower, PitchCommandIsMinusTheGradientOfTheCostInPitch) {
  // E_P measured by flying the body at pitch +- h over flat ground: the P-frame q equals
  // dE/d(pitch) (theta_P = -pitch), so the pitch-rate command -q descends E.
  constexpr double kH = 1e-5, kTol = 2e-8;  // central differences, as in 2D
  const SphereGrid grid(64, 32);
  const Eigen::Matrix3d R_BP = PitchFrame_R_BP();
  const std::vector<double> w = BandQuadratureWeights(grid);
  auto kappa_at = [&](double pitch) {
    const Vehicle3DState s{Eigen::Vector3d(0, 0, 1.3), 0.0, pitch};
    return ComputeKappa(SampleSphereFlow(grid, Vehicle3D::Orientation_WB(s) * R_BP, s.p_W,
                                         Eigen::Vector3d::UnitX(), FlatGround()), w);
  };
  for (double pitch : {-0.7, -0.2, 0.1, 0.5}) {
    for (double theta_r : {0.0, 0.4, -0.3}) {
      const double q = EvaluateReference3D(grid, kappa_at(pitch), theta_r, 0.0).q;
      const double dE_dpitch = (EvaluateReference3D(grid, kappa_at(pitch + kH), theta_r, 0.0).cost -
                                EvaluateReference3D(grid, kappa_at(pitch - kH), theta_r, 0.0).cost) /
                               (2 * kH);
      EXPECT_NEAR(q, dE_dpitch, kTol) << "pitch=" << pitch << " theta_r=" << theta_r;
    }
  }
}

TEST(TerrainFollower, ResampledFlowMatchesDirectSampling) {
  // Bilinear interpolation on a 128 x 64 grid (step 0.05 rad) of a field with curvature
  // ~ flow / rad^2: error ~ step^2 / 8 * |flow''| relative, a few 1e-3; the ground's
  // horizon kink adds an O(step) error on the rays next to it, so compare the band
  // integrals (kappa) that the controller uses rather than single rays.
  const SphereGrid grid_B(128, 64), grid_P(64, 32);
  const Vehicle3DState s{Eigen::Vector3d(0, 0, 1.0), 0.3, 0.2};
  const Eigen::Matrix3d R_WB = Vehicle3D::Orientation_WB(s);
  const Eigen::Matrix3d R_BP = PitchFrame_R_BP();
  const Eigen::Vector3d v(1, 0, 0);
  const SphereFlow flow_B = SampleSphereFlow(grid_B, R_WB, s.p_W, v, FlatGround());
  const SphereFlow resampled = ResampleSphereFlow(flow_B, R_BP, grid_P);
  const SphereFlow direct = SampleSphereFlow(grid_P, R_WB * R_BP, s.p_W, v, FlatGround());
  const std::vector<double> w = BandQuadratureWeights(grid_P);
  const SphereKappa kr = ComputeKappa(resampled, w), kd = ComputeKappa(direct, w);
  ASSERT_EQ(kr.usable_count, grid_P.n_azimuth());
  EXPECT_NEAR(kr.mu3_per_s, kd.mu3_per_s, 0.01 * kd.mu3_per_s);
  EXPECT_NEAR(kr.theta_fit_rad, kd.theta_fit_rad, 0.01);
  for (std::size_t i = 0; i < grid_P.n_azimuth(); ++i) {
    EXPECT_LT((kr.kappa_S[i] - kd.kappa_S[i]).norm(), 0.01 * kd.mu3_per_s) << i;
  }
  // Invalid input samples make their neighbourhood invalid, not zero.
  SphereFlow holed = flow_B;
  holed.valid[grid_B.index(0, 32)] = 0;
  const SphereFlow r2 = ResampleSphereFlow(holed, R_BP, grid_P);
  EXPECT_LT(std::count(r2.valid.begin(), r2.valid.end(), 0), 8);
  EXPECT_GT(std::count(r2.valid.begin(), r2.valid.end(), 0), 0);
}

TEST(TerrainFollower, ClosedLoopSettlesAtTheDesiredHeightOverFlatGround) {
  // One short flight (slopes, a sinusoid and a wall are in closed_loop_3d_slow_test):
  // from 2 m, nose up 0.3 rad, desired 1 m; a plane is the exact model.
  FlightOptions3D o;
  o.n_azimuth = 32;
  o.n_elevation = 16;
  o.duration_s = 15.0;
  o.dt_s = 0.04;
  o.steer_yaw = false;
  o.steer_pitch = true;
  o.terrain.plane.steering_gain_per_s = 0.5;
  const FlightLog3D log = FlyAnalytic(FlatGround(), Vehicle3DState{Eigen::Vector3d(0, 0, 2.0), 0.0, 0.3}, o);
  ASSERT_FALSE(log.collided);
  EXPECT_NEAR(log.samples.back().clearance_m, 1.0, 0.01);
  EXPECT_NEAR(log.samples.back().state.pitch_rad, 0.0, 0.01);
}

TEST(TerrainFollower, InPlaneRateOfTheGroundAloneIsVOverH) {
  // DistanceMeasure::kInPlane's claim for one plane: mu_xy = v cos(psi_P) / h, and the
  // level ground has psi_P = 0, so 1.0/s at h = 1 m, v = 1 m/s, for any pitch and for
  // the full band as for a window (the band rule is exact for one plane).
  constexpr double kTol = 1e-12;
  const SphereGrid grid(64, 32);
  const Eigen::Matrix3d R_BP = PitchFrame_R_BP();
  for (double hw : {kPi / 2, 0.6}) {
    TerrainFollowerParams p;
    p.plane.band_half_width_rad = hw;
    const TerrainFollower law(grid, p);
    for (double pitch : {-0.4, 0.0, 0.25}) {
      const Vehicle3DState s{Eigen::Vector3d(0, 0, 1.0), 0.2, pitch};
      const SphereFlow f = SampleSphereFlow(grid, Vehicle3D::Orientation_WB(s) * R_BP, s.p_W,
                                            Eigen::Vector3d(1, 0, 0), FlatGround());
      EXPECT_NEAR(law.Update(f).plane.mu_in_plane_per_s, 1.0, kTol) << hw << " " << pitch;
    }
  }
}

// The canyon of worlds/builtin_worlds.cpp as half-spaces: floor z = 0, walls y = +-3.
AnalyticScene3D CanyonScene() {
  AnalyticScene3D s;
  s.planes.push_back({Eigen::Vector3d(0, 0, -1), 0.0});
  s.planes.push_back({Eigen::Vector3d(0, 1, 0), 3.0});
  s.planes.push_back({Eigen::Vector3d(0, -1, 0), 3.0});
  return s;
}

// Independent reference for the P-frame in-plane rate of a level body at p in the
// canyon: kappa^P_y(a) = int_{-B}^{B} f_y(g) [rho(g) - rho(-g)] db by a fine midpoint
// rule (the integrand has kinks where the nearest surface changes, so no grid rule is
// exact), rho(g) = max(0, max_k n_k.g / d_k) of the convex free space, projected on the
// fit's basis sin a sin 2a, cos a sin 2a over a fine uniform azimuth grid (orthogonal
// there), mu_xy = hypot(a1, a2) / s3. With `additive`, rho(g) - rho(-g) is replaced by
// sum_k n_k.g / d_k (each ray sees every plane): the ground alone then gives v / h.
double InPlaneRateByQuadrature(const Eigen::Vector3d& p_W, double edge_rad, bool additive) {
  const AnalyticScene3D scene = CanyonScene();
  const Eigen::Matrix3d R_WP = PitchFrame_R_BP();  // level, yaw 0: R_WB = I
  constexpr int kNa = 720, kNb = 6000;
  const auto rho = [&](const Eigen::Vector3d& g_W) {
    double r = 0;
    for (const auto& pl : scene.planes) {
      r = std::max(r, pl.normal_W.dot(g_W) / (pl.offset_m - pl.normal_W.dot(p_W)));
    }
    return r;
  };
  const auto rho_sum = [&](const Eigen::Vector3d& g_W) {
    double r = 0;
    for (const auto& pl : scene.planes) r += pl.normal_W.dot(g_W) / (pl.offset_m - pl.normal_W.dot(p_W));
    return r;
  };
  double a1 = 0, a2 = 0, n1 = 0, n2 = 0;
  for (int i = 0; i < kNa; ++i) {
    const double a = kTwoPi * (i + 0.5) / kNa;
    double ky = 0;
    for (int j = 0; j < kNb; ++j) {
      const double b = -edge_rad + 2 * edge_rad * (j + 0.5) / kNb;
      const Eigen::Vector3d g_P = RayFromAzimuthElevation(a, b);
      const Eigen::Vector3d g_W = R_WP * g_P;
      const double drho = additive ? rho_sum(g_W) : rho(g_W) - rho(-g_W);
      // f = -(v - (v.g) g) with v = e_x (P), y component: (v.g) g_y.
      ky += g_P.x() * g_P.y() * drho;
    }
    ky *= 2 * edge_rad / kNb;
    const double b1 = std::sin(a) * std::sin(2 * a), b2 = std::cos(a) * std::sin(2 * a);
    a1 += b1 * ky, n1 += b1 * b1;
    a2 += b2 * ky, n2 += b2 * b2;
  }
  return std::hypot(a1 / n1, a2 / n2) / BandShapeForEdge(edge_rad).s3;
}

TEST(TerrainFollower, InPlaneRateInTheCanyonCornerIsTheOcclusionDeficit) {
  // 1 m from the left wall and 1 m above the floor (the canyon's start), v = 1 m/s.
  // The fit is linear in kappa, and additive band integrals give the ground's v / h =
  // 1.0/s exactly; the ideal in-plane rate is below it only because the rays that see
  // both the near wall and the floor contribute max(.) instead of the sum (the wall
  // hides the floor beyond it). The 64 x 32 grid's rule is not exact on the kinked
  // integrand: measured 0.0006 (full band) and 0.0011 (45 deg) from the fine
  // quadrature (30 deg: see the printout), so a 0.005 tolerance.
  constexpr double kGridTol = 0.005, kQuadTol = 1e-3;  // kQuadTol: midpoint h^2 on 6000 nodes
  const SphereGrid grid(64, 32);
  const Eigen::Vector3d p_W(0, 2, 1);
  for (double hw : {kPi / 2, kPi / 4, kPi / 6}) {
    TerrainFollowerParams tp;
    tp.plane.band_half_width_rad = hw;
    const TerrainFollower law(grid, tp);
    const double edge = BandEdgeRad(grid, hw);
    const SphereFlow f = SampleSphereFlow(grid, PitchFrame_R_BP(), p_W, Eigen::Vector3d(1, 0, 0),
                                          CanyonScene());
    const double mu_grid = law.Update(f).plane.mu_in_plane_per_s;
    const double mu_ref = InPlaneRateByQuadrature(p_W, edge, false);
    EXPECT_NEAR(InPlaneRateByQuadrature(p_W, edge, true), 1.0, kQuadTol) << hw;
    EXPECT_NEAR(mu_grid, mu_ref, kGridTol) << hw;
    std::printf("band half-width %.3f rad: in-plane rate %.4f/s on 64x32, %.4f/s by quadrature\n",
                hw, mu_grid, mu_ref);
    if (hw == kPi / 2) {
      EXPECT_LT(mu_ref, 0.75);  // the measured 0.69/s of docs/paper-3d.md 9b
      EXPECT_GT(mu_ref, 0.6);
    }
  }
}

TEST(WallTerrainFollower, WindowedBandsSettleTheWallAndGroundCycle) {
  // Wall y = 2, ground z = 0, desired 1 m from both, from 1 m off each (docs/paper-3d.md
  // Section 7: with full bands a cycle, wall [0.60, 1.39] m, ground [0.68, 1.55] m). With
  // the sim's windows, 45 deg (B) and 30 deg (P), the shared rays leave each law and the
  // flight is to settle: both clearances steady within kSteady_m over 20-30 s. The full-band
  // flight is flown too, so the test fails if the windows do not change the outcome.
  constexpr double kSteady_m = 0.02, kCycle_m = 0.3;
  AnalyticScene3D scene = FlatGround();
  scene.planes.push_back({Eigen::Vector3d(0, 1, 0), 2.0});
  auto spans = [&](double wall_band, double ground_band) {
    FlightOptions3D o;
    o.duration_s = 30.0;
    o.steer_yaw = o.steer_pitch = true;
    o.wall.steering_gain_per_s = o.terrain.plane.steering_gain_per_s = 0.5;
    o.wall.band_half_width_rad = wall_band;
    o.terrain.plane.band_half_width_rad = ground_band;
    const FlightLog3D log = FlyAnalytic(scene, Vehicle3DState{Eigen::Vector3d(0, 1, 1.0), 0.0, 0.0}, o);
    EXPECT_FALSE(log.collided);
    const WallGroundSpans sp = SpansFrom(log, 20.0, 2.0);
    std::printf("bands %.2f/%.2f rad: wall [%.3f, %.3f] m, ground [%.3f, %.3f] m over 20-30 s\n",
                wall_band, ground_band, sp.wall_lo, sp.wall_hi, sp.ground_lo, sp.ground_hi);
    return std::pair{sp.wall_hi - sp.wall_lo, sp.ground_hi - sp.ground_lo};
  };
  const auto [w_full, g_full] = spans(kPi / 2, kPi / 2);
  const auto [w_win, g_win] = spans(kPi / 4, kPi / 6);
  EXPECT_GT(std::max(w_full, g_full), kCycle_m);
  EXPECT_LT(w_win, kSteady_m);
  EXPECT_LT(g_win, kSteady_m);
}

}  // namespace
}  // namespace wallflow::control
