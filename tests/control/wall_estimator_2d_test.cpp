// The wall estimator (control/wall_estimator_2d.h) against the exact-arc unicycle beside a
// straight wall, the Kalman filter's closed-form variance and the kinematic bound.
#include "control/wall_estimator_2d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "control/frames.h"
#include "control/single_wall.h"
#include "control/unicycle.h"

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;
double Sq(double x) { return x * x; }

// A single-wall fit of the given heading, mu and coverage (as FitSingleWall returns).
SingleWallFit Fit(double theta_rad, double mu_per_s, double coverage) {
  SingleWallFit f;
  f.ok = true;
  f.theta_rad = theta_rad;
  f.mu_per_s = mu_per_s;
  f.coverage = coverage;
  return f;
}

TEST(PropagateBelief, TracksTheUnicycleBesideAStraightWall) {
  // Independent reference: the exact-arc unicycle (control/unicycle.h) in the world,
  // wall y = 0 on the left of a vehicle heading +x at y = -d0: theta = yaw, d = -y.
  constexpr double kTol = 1e-9;  // both integrate the same arc exactly; rounding over 400 steps
  const double v = 0.5, dt = 0.05;
  const Unicycle uni(v);
  for (double omega : {0.0, 0.3, -0.8}) {
    UnicycleState s;
    s.p_W = {0.0, -1.5};
    s.yaw_rad = 0.2;
    WallBelief2D b{true, 0.2, v / 1.5};
    for (int k = 0; k < 40; ++k) {
      s = uni.Step(s, omega, dt);
      b = PropagateBelief(b, omega, v, dt);
    }
    EXPECT_NEAR(v / b.mu_per_s, -s.p_W.y(), kTol) << "omega=" << omega;
    EXPECT_NEAR(std::remainder(b.theta_rad - s.yaw_rad, 2 * kPi), 0.0, kTol);
  }
  const WallBelief2D none{};
  EXPECT_FALSE(PropagateBelief(none, 0.1, v, dt).valid);
}


TEST(WallEstimator2D, PredictIntegratesTheMeasuredRotationOfABounce) {
  // Beside the wall y = 0 (on the left, theta = yaw, d = -y), the vehicle flies the exact
  // arc and at the end of one step is turned by 0.8 rad without a command (a bounce).
  // The gyro's mean rate over that step includes the turn; the estimator, given it,
  // must end with the true heading (theta_dot = yaw rate: exact up to rounding) and a
  // distance within v dt of the truth (both paths of that step have length v dt).
  const double v = 0.5, dt = 0.05, omega = 0.2, turn = 0.8;
  const Unicycle uni(v);
  UnicycleState s;
  s.p_W = {0.0, -1.2};
  s.yaw_rad = 0.1;
  WallEstimator2D est(WallEstimator2DParams{});
  est.Correct(Fit(s.yaw_rad, v / 1.2, 1.0), WallSide::kLeft, true, std::nullopt);
  for (int k = 0; k < 20; ++k) {
    s = uni.Step(s, omega, dt);
    double measured = omega;
    if (k == 10) {
      s.yaw_rad += turn;
      measured += turn / dt;
    }
    est.Predict(measured, v, dt);
  }
  EXPECT_NEAR(std::remainder(est.belief().theta_rad - s.yaw_rad, 2 * kPi), 0.0, 1e-12);
  EXPECT_NEAR(v / est.belief().mu_per_s, -s.p_W.y(), v * dt);
  EXPECT_GT(std::abs(v / est.belief().mu_per_s - -s.p_W.y()), 1e-6)
      << "the arc through the turn is not the true path, so not exact";
}

TEST(MuFloorAfter, IsTheMuOfFlyingStraightAwayFromTheWall) {
  // The fastest the distance to a wall can grow is v (flying straight away from it):
  // d' = d + v dt, so the floor is exactly v / (d + v dt).
  constexpr double kRel = 1e-15;
  for (double v : {0.3, 1.0}) {
    for (double d : {0.4, 2.0, 9.0}) {
      EXPECT_NEAR(MuFloorAfter(v / d, 0.05), v / (d + v * 0.05), kRel * v / d);
    }
  }
  EXPECT_EQ(MuFloorAfter(0.0, 0.05), 0.0);
  EXPECT_EQ(MuFloorAfter(-1.0, 0.05), 0.0);
}


TEST(WallEstimator2D, TheFloorBoundsTheLastRegulatedMuAndFallsWithoutFlow) {
  // After a step whose regulation used mu = 0.5, the floor one interval later is
  // MuFloorAfter(0.5) = v / (d + v dt); steps without flow let it fall by the same bound
  // each interval (the nearest wall receding at v), whatever the belief does.
  const double dt = 0.05;
  WallEstimator2D est(WallEstimator2DParams{});
  est.Predict(0.0, 0.5, dt);
  EXPECT_EQ(est.belief().mu_floor_per_s, 0.0) << "no bound before any flow";
  est.Correct(Fit(0.1, 0.4, 1.0), WallSide::kLeft, true, 0.5);
  est.Predict(0.0, 0.5, dt);
  double floor = 0.5 / (1.0 + 0.5 * dt);
  EXPECT_DOUBLE_EQ(est.belief().mu_floor_per_s, floor);
  for (int k = 0; k < 3; ++k) {
    est.Correct(SingleWallFit{}, WallSide::kLeft, false, std::nullopt);
    est.Predict(0.0, 0.5, dt);
    floor = floor / (1.0 + floor * dt);
    EXPECT_DOUBLE_EQ(est.belief().mu_floor_per_s, floor) << k;
  }
}

TEST(WallEstimator2D, ThinOrRefusedFitsDoNotReplaceTheBelief) {
  // The left wall seen only within 50 deg of the heading and the tail (fit coverage 0.34,
  // the least eigenvalue of the sin^4 / sin^2 cos^2 Gram matrix on those arcs over pi/4):
  // with belief_min_coverage 0.5 the belief stays the previous one; a full-circle fit
  // replaces it (exact for one wall), unless the caller refuses it (use_fit false).
  constexpr double kTol = 1e-12;  // the fit is exact up to rounding
  const BearingGrid grid(80);
  CircleFlow thin = SingleWallCircleFlow(grid, 0.2, 0.5);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (std::abs(std::sin(grid.alpha_rad(i))) > std::sin(50 * kPi / 180)) thin.valid[i] = 0;
  }
  const SingleWallFit thin_fit = FitSingleWall(grid, Kappa(thin, AntipodePolicy::kRequireBoth));
  ASSERT_TRUE(thin_fit.ok);
  ASSERT_LT(thin_fit.coverage, 0.5);
  EXPECT_NEAR(thin_fit.theta_rad, 0.2, kTol) << "the thin fit itself is exact";
  WallEstimator2DParams p;
  p.belief_min_coverage = 0.5;
  const WallEstimator2D est(p);
  WallBelief2D previous{true, 0.05, 0.4};
  previous.side = WallSide::kLeft;
  const WallBelief2D kept = est.Corrected(previous, thin_fit, WallSide::kRight);
  EXPECT_EQ(kept.theta_rad, previous.theta_rad);
  EXPECT_EQ(kept.mu_per_s, previous.mu_per_s);
  EXPECT_EQ(kept.side, WallSide::kLeft);
  const SingleWallFit full =
      FitSingleWall(grid, Kappa(SingleWallCircleFlow(grid, 0.2, 0.5), AntipodePolicy::kRequireBoth));
  const WallBelief2D next = est.Corrected(previous, full, WallSide::kLeft);
  EXPECT_NEAR(next.theta_rad, 0.2, kTol);
  EXPECT_NEAR(next.mu_per_s, 0.5, kTol);
  WallEstimator2D stepped(p);
  stepped.Correct(full, WallSide::kLeft, /*use_fit=*/false, std::nullopt);
  EXPECT_FALSE(stepped.belief().valid);
  stepped.Correct(full, WallSide::kLeft, /*use_fit=*/true, std::nullopt);
  EXPECT_NEAR(stepped.belief().theta_rad, 0.2, kTol);
}

TEST(BeliefFilter, IsTheInformationWeightedMeanOfTheFitsOverTheExactMotion) {
  // Beside a straight wall (the exact-arc unicycle, wall y = 0 on the left: theta =
  // yaw, d = -y), fits = truth + Gaussian noise of sigma / sqrt(coverage), coverage
  // random in [0.1, 1]. Without drift theta is a linear-Gaussian problem whose optimal
  // variance from theta's fits alone has the closed form 1 / sum(coverage_k / sigma^2),
  // which the filter's may only undercut (the 1/mu fits add information through the
  // motion); its actual errors over 400 trials must have the variance it reports.
  const double v = 0.5, dt = 0.05, sigma = 0.105;
  constexpr int kSteps = 200, kTrials = 400;
  // Mean of kTrials squared errors over their variance: chi^2 / n, sd sqrt(2 / n) = 0.07.
  constexpr double kNeesTol = 0.25;
  WallEstimator2DParams p;
  p.belief_filter = true;
  p.belief_filter_params.theta_drift_rad_per_sqrt_s = 0.0;
  p.belief_filter_params.inv_mu_drift_s_per_sqrt_s = 0.0;
  p.belief_filter_params.gate_sigmas = 100.0;  // Gaussian fits never leave it.
  const WallEstimator2D est(p);
  const Unicycle uni(v);
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.1, 1.0);
  double nees = 0.0, sq_theta = 0.0, sq_inv_mu = 0.0, first_sq_theta = 0.0, inv_mu_var = 0.0;
  for (int trial = 0; trial < kTrials; ++trial) {
    UnicycleState s;
    s.p_W = {0.0, -1.5};
    s.yaw_rad = -0.6;  // Weaving: theta = -0.6 cos(t / 2), d within 1.5 +- 0.6 m.
    WallBelief2D b{};
    double information = 0.0;
    for (int k = 0; k < kSteps; ++k) {
      const double coverage = uniform(rng);
      const double d = -s.p_W.y();
      const double theta_fit = s.yaw_rad + sigma / std::sqrt(coverage) * gauss(rng);
      const double inv_mu_fit = d / v * (1.0 + 0.07 / std::sqrt(coverage) * gauss(rng));
      b = est.Corrected(b, Fit(WrapTwoPi(theta_fit), 1.0 / inv_mu_fit, coverage), WallSide::kLeft);
      if (k == 0) first_sq_theta += Sq(WrapPi(b.theta_rad - s.yaw_rad));
      information += coverage / (sigma * sigma);
      // theta's fits alone give 1 / information; 1/mu's, correlated with theta
      // through the motion, can only add to it.
      ASSERT_LE(b.theta_var_rad2, (1.0 + 1e-12) / information) << "step " << k;
      if (k == 0) {
        ASSERT_NEAR(b.theta_var_rad2, 1.0 / information, 1e-12 / information);
      }
      const double omega = 0.3 * std::sin(0.5 * k * dt);
      s = uni.Step(s, omega, dt);
      b = PropagateBelief(b, omega, v, dt, p.belief_filter_params);
    }
    const double e = WrapPi(b.theta_rad - s.yaw_rad);
    nees += e * e / b.theta_var_rad2;
    sq_theta += e * e;
    sq_inv_mu += Sq(1.0 / b.mu_per_s - (-s.p_W.y()) / v);
    inv_mu_var += b.inv_mu_var_s2;
  }
  EXPECT_NEAR(nees / kTrials, 1.0, kNeesTol) << "errors consistent with the reported variance";
  // 200 fits of mean coverage 0.55: the error is about sigma / 10, one fit's sigma / 0.74.
  EXPECT_LT(std::sqrt(sq_theta / kTrials), 0.15 * std::sqrt(first_sq_theta / kTrials));
  // 1/mu: the drift of d through theta is linearised, so only the size is checked.
  EXPECT_NEAR(std::sqrt(sq_inv_mu / kTrials), std::sqrt(inv_mu_var / kTrials),
              0.2 * std::sqrt(inv_mu_var / kTrials));
}

TEST(BeliefFilter, PropagationGrowsTheVariancesByTheDriftAndMovesAsTheUnfilteredBelief) {
  constexpr double kTol = 1e-15;
  const double v = 0.5, dt = 0.05, omega = 0.4;
  BeliefFilterParams noise;
  WallBelief2D b{true, 0.3, 0.5};
  b.theta_var_rad2 = 1e-3;
  b.inv_mu_var_s2 = 2e-3;
  const WallBelief2D plain = PropagateBelief(b, omega, v, dt);
  const WallBelief2D filtered = PropagateBelief(b, omega, v, dt, noise);
  EXPECT_EQ(filtered.theta_rad, plain.theta_rad);
  EXPECT_EQ(filtered.mu_per_s, plain.mu_per_s);
  EXPECT_NEAR(filtered.theta_var_rad2, 1e-3 + Sq(noise.theta_drift_rad_per_sqrt_s) * dt, kTol);
  EXPECT_NEAR(filtered.inv_mu_var_s2,
              2e-3 + Sq(std::cos(0.3) * dt) * 1e-3 + Sq(noise.inv_mu_drift_s_per_sqrt_s) * dt, kTol);
  // A theta error e turns into a 1/mu error -cos(theta) dt e: the covariance that carries it.
  EXPECT_NEAR(filtered.theta_inv_mu_cov_rad_s, -std::cos(0.3) * dt * 1e-3, kTol);
  // An unfiltered belief (zero variances) stays unfiltered.
  const WallBelief2D last_fit{true, 0.3, 0.5};
  EXPECT_EQ(PropagateBelief(last_fit, omega, v, dt, noise).theta_var_rad2, 0.0);
}

TEST(BeliefFilter, RejectsAnOutlierAndRestartsOnAnotherWallOnlyAfterEnoughFitsInARow) {
  WallEstimator2DParams p;
  p.belief_filter = true;
  const WallEstimator2D est(p);
  const BeliefFilterParams& f = p.belief_filter_params;
  WallBelief2D b{};
  for (int k = 0; k < 50; ++k) b = est.Corrected(b, Fit(0.1, 0.5, 1.0), WallSide::kLeft);
  ASSERT_NEAR(b.theta_rad, 0.1, 1e-12);
  ASSERT_NEAR(b.theta_var_rad2, Sq(f.theta_sigma_rad) / 50, 1e-12);
  // The next wall, a quarter turn away, seen with full coverage: kept out of the mean,
  // counted, and taken only at the reset_after-th fit in a row.
  const double other = 0.1 + kPi / 2;
  WallBelief2D c = b;
  for (int k = 1; k < f.reset_after; ++k) {
    c = est.Corrected(c, Fit(other, 0.8, 1.0), WallSide::kLeft);
    EXPECT_EQ(c.theta_rad, b.theta_rad) << k;
    EXPECT_EQ(c.rejected_in_a_row, k);
  }
  c = est.Corrected(c, Fit(other, 0.8, 1.0), WallSide::kLeft);
  EXPECT_NEAR(c.theta_rad, other, 1e-12);
  EXPECT_NEAR(c.mu_per_s, 0.8, 1e-12);
  EXPECT_NEAR(c.theta_var_rad2, Sq(f.theta_sigma_rad), 1e-15);
  EXPECT_EQ(c.rejected_in_a_row, 0);
  // A fit inside the gate clears the count; thin fits outside it never restart.
  WallBelief2D d = est.Corrected(b, Fit(other, 0.8, 1.0), WallSide::kLeft);
  d = est.Corrected(d, Fit(0.1, 0.5, 1.0), WallSide::kLeft);
  EXPECT_EQ(d.rejected_in_a_row, 0);
  for (int k = 0; k < 3 * f.reset_after; ++k) {
    d = est.Corrected(d, Fit(other, 0.8, 0.5 * f.reset_coverage), WallSide::kLeft);
  }
  EXPECT_NEAR(d.theta_rad, 0.1, 1e-12);
  EXPECT_EQ(d.rejected_in_a_row, 0);
}

TEST(WallEstimator2D, BadParametersThrowNamingThem) {
  auto expect_throw_naming = [](WallEstimator2DParams p, const std::string& name) {
    try {
      WallEstimator2D est(p);
      ADD_FAILURE() << "no throw for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  WallEstimator2DParams p;
  p.belief_min_coverage = 1.5;
  expect_throw_naming(p, "belief_min_coverage");
  p = {};
  p.belief_filter_params.theta_sigma_rad = 0.0;
  expect_throw_naming(p, "theta_sigma_rad");
  p = {};
  p.belief_filter_params.gate_sigmas = std::nan("");
  expect_throw_naming(p, "gate_sigmas");
  p = {};
  p.belief_filter_params.inv_mu_drift_s_per_sqrt_s = -1.0;
  expect_throw_naming(p, "inv_mu_drift_s_per_sqrt_s");
  p = {};
  p.belief_filter_params.reset_after = 0;
  expect_throw_naming(p, "reset_after");
  p = {};
  p.belief_filter_params.reset_coverage = -0.1;
  expect_throw_naming(p, "reset_coverage");
}

}  // namespace
}  // namespace wallflow::control
