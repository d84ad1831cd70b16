// Monte Carlo of the flow noise the singular-angle treatments let through, at the
// paper's noise level (Gaussian, sigma = 11.6 % of the mean |flow|, 80 bearings),
// fixed seed. Prints the table quoted in docs/control-2d.md and checks the ordering
// that motivates the defaults. Labelled slow: 26 s under the sanitizers, 4 s in Release.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

#include "control/qcurve.h"
#include "control/single_wall.h"
#include "control/unicycle.h"
#include "control/wall_law_2d.h"

namespace wallflow::control {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kRelNoise = 0.116;  // 0.003 / 0.0258, the paper's Section 4
constexpr int kTrials = 20000;

struct Stats {
  double mean = 0, sd = 0;
};

template <typename F>
Stats MonteCarlo(const CircleFlow& ideal, std::uint32_t seed, F f) {
  double mean_abs = 0.0;
  for (double v : ideal.flow_rad_per_s) mean_abs += std::abs(v);
  mean_abs /= static_cast<double>(ideal.size());
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, kRelNoise * mean_abs);
  double s = 0, s2 = 0;
  for (int t = 0; t < kTrials; ++t) {
    CircleFlow f2 = ideal;
    for (double& v : f2.flow_rad_per_s) v += n(rng);
    const double x = f(f2);
    s += x;
    s2 += x * x;
  }
  Stats st;
  st.mean = s / kTrials;
  st.sd = std::sqrt(std::max(0.0, s2 / kTrials - st.mean * st.mean));
  return st;
}

const char* Name(MuEstimator e) {
  switch (e) {
    case MuEstimator::kPaperCscSquared: return "paper csc^2 (eq 2)";
    case MuEstimator::kHarmonicFit: return "harmonic fit {1,cos2a,sin2a}";
    case MuEstimator::kModelFit: return "model fit {sin^2 a, sin a cos a}";
  }
  return "?";
}
const char* Name(DerivativeForm e) {
  switch (e) {
    case DerivativeForm::kPaperTan: return "paper tan (eq 7)";
    case DerivativeForm::kRegularizedTan: return "regularised tan";
    case DerivativeForm::kModelFit: return "model-fit derivative";
  }
  return "?";
}

TEST(Noise2D, MuEstimators) {
  const BearingGrid grid(80);
  const double mu = 1.0;
  std::printf("\n| mask | theta (deg) | estimator | mean mu / mu | sd mu / mu |\n|---|---|---|---|---|\n");
  double sd_csc = 0, sd_harm = 0, sd_model = 0;
  for (int mask_case = 0; mask_case < 2; ++mask_case) {
    for (double theta_deg : {0.0, 30.0}) {
      CircleFlow ideal = SingleWallCircleFlow(grid, theta_deg * kPi / 180, mu);
      if (mask_case == 1) {
        ideal.valid = MaskFromRanges(grid, {{0, 40 * kPi / 180}, {100 * kPi / 180, 130 * kPi / 180}});
        // Where the wall is textureless the ray still hits it; its antipode escapes
        // (valid zero flow): one-sided kappa keeps the measured side.
        for (std::size_t i = 0; i < grid.size(); ++i) {
          if (ideal.flow_rad_per_s[i] == 0.0) ideal.valid[i] = 1;
        }
      }
      for (auto est : {MuEstimator::kPaperCscSquared, MuEstimator::kHarmonicFit,
                       MuEstimator::kModelFit}) {
        const AntipodePolicy pol = AntipodePolicy::kRequireBoth;
        const Stats st = MonteCarlo(ideal, 1234, [&](const CircleFlow& f) {
          return EstimateMu(grid, Kappa(f, pol), est);
        });
        std::printf("| %s | %.0f | %s | %.4f | %.4f |\n", mask_case ? "0:40,100:130 deg" : "full",
                    theta_deg, Name(est), st.mean / mu, st.sd / mu);
        if (mask_case == 0 && theta_deg == 0.0) {
          (est == MuEstimator::kPaperCscSquared ? sd_csc
           : est == MuEstimator::kHarmonicFit   ? sd_harm
                                                : sd_model) = st.sd;
        }
      }
    }
  }
  EXPECT_LT(sd_harm, sd_csc);
  EXPECT_LT(sd_model, sd_harm);
}

TEST(Noise2D, DerivativeForms) {
  const BearingGrid grid(80);
  struct Config {
    DerivativeForm form;
    double eps;
  };
  const Config configs[] = {{DerivativeForm::kPaperTan, 0.0},
                            {DerivativeForm::kRegularizedTan, 0.05},
                            {DerivativeForm::kRegularizedTan, 0.1},
                            {DerivativeForm::kRegularizedTan, 0.2},
                            {DerivativeForm::kRegularizedTan, 0.4},
                            {DerivativeForm::kModelFit, 0.0}};
  std::printf("\n| theta (deg) | derivative | q noise-free | mean q | sd q | -dq/dtheta at 0 | sd q / slope (deg) | sd q / abs(q) |\n|---|---|---|---|---|---|---|---|\n");
  double ratio_paper = 0, ratio_reg = 0, ratio_fit = 0;
  for (double theta_deg : {0.0, 30.0}) {
    const CircleFlow ideal = SingleWallCircleFlow(grid, theta_deg * kPi / 180, 1.0);
    for (const Config& c : configs) {
      WallLaw2DParams p;
      p.side = WallSide::kLeft;
      p.distance_control = false;
      p.derivative_form = c.form;
      if (c.eps > 0) p.tan_regularization = c.eps;
      const WallLaw2D wf(p);
      const double q0 = wf.Update(ideal).q;
      // Noise-free slope at the equilibrium theta = theta_r = 0 (central difference).
      const double slope = (wf.Update(SingleWallCircleFlow(grid, 1e-6, 1.0)).q -
                            wf.Update(SingleWallCircleFlow(grid, -1e-6, 1.0)).q) / 2e-6;
      const Stats st = MonteCarlo(ideal, 99, [&](const CircleFlow& f) { return wf.Update(f).q; });
      const double ratio_deg = st.sd / std::abs(slope) * 180 / kPi;
      const std::string name = c.form == DerivativeForm::kRegularizedTan
                                   ? "regularised tan, eps=" + std::to_string(c.eps).substr(0, 4)
                                   : Name(c.form);
      const std::string rel =
          theta_deg == 0.0 ? "-" : std::to_string(st.sd / std::abs(q0)).substr(0, 6);
      std::printf("| %.0f | %s | %.4f | %.4f | %.4f | %.4f | %.2f | %s |\n", theta_deg,
                  name.c_str(), q0, st.mean, st.sd, -slope, ratio_deg, rel.c_str());
      if (theta_deg == 0.0) {
        if (c.form == DerivativeForm::kPaperTan) ratio_paper = ratio_deg;
        if (c.form == DerivativeForm::kModelFit) ratio_fit = ratio_deg;
        if (c.form == DerivativeForm::kRegularizedTan && c.eps == 0.1) ratio_reg = ratio_deg;
      }
    }
  }
  // The point of the treatments: less heading-equivalent noise than the literal tan
  // at the equilibrium.
  EXPECT_LT(ratio_reg, ratio_paper);
  EXPECT_LT(ratio_fit, ratio_paper);
}


TEST(Noise2D, ClosedLoopAlongOneWall) {
  // One simulated hour at 20 Hz along the infinite wall y = 0 (wall on the left,
  // d = -y, theta = yaw), v = 1 m/s, d_desired = 1 m (mu_r = 1/s), k = 1 s, unit
  // steering gain, switching on. Noise: fixed sigma = 11.6 % of the mean |flow| at
  // the desired state (mean |phi| = mu/4 at theta = 0, so sigma = 0.029 rad/s).
  // A biased mu shows as a distance offset: the loop settles where mu_hat = mu_r.
  const BearingGrid grid(80);
  const double v = 1.0, dt = 0.05, sigma = kRelNoise * 0.25;
  const Unicycle uni(v);
  struct Config {
    const char* name;
    MuEstimator mu;
    DerivativeForm form;
  };
  const Config configs[] = {
      {"paper: csc^2 + tan", MuEstimator::kPaperCscSquared, DerivativeForm::kPaperTan},
      {"csc^2 + regularised tan", MuEstimator::kPaperCscSquared, DerivativeForm::kRegularizedTan},
      {"harmonic fit + regularised tan", MuEstimator::kHarmonicFit, DerivativeForm::kRegularizedTan},
      {"model fit + tan", MuEstimator::kModelFit, DerivativeForm::kPaperTan},
      {"model fit + regularised tan (default)", MuEstimator::kModelFit, DerivativeForm::kRegularizedTan},
      {"model fit + model-fit derivative", MuEstimator::kModelFit, DerivativeForm::kModelFit},
  };
  std::printf("\n| mu / derivative | mean d (m) | sd d (m) | min d (m) | sd heading (deg) | rms yaw rate (rad/s) |\n|---|---|---|---|---|---|\n");
  double mean_d_default = 0, mean_d_paper = 0;
  for (const Config& c : configs) {
    WallLaw2DParams p;
    p.mu_ref_per_s = 1.0;
    p.gain_k_s = 1.0;
    p.mu_estimator = c.mu;
    p.derivative_form = c.form;
    const WallLaw2D wf(p);
    std::mt19937 rng(2024);
    std::normal_distribution<double> noise(0.0, sigma);
    UnicycleState s;
    s.p_W = {0.0, -1.0};
    double sd = 0, sd2 = 0, sh2 = 0, sw2 = 0, min_d = 1e9;
    int n = 0;
    constexpr int kSteps = 72000;  // 1 h
    for (int k = 0; k < kSteps; ++k) {
      const double d = -s.p_W.y();
      ASSERT_GT(d, 0.0) << c.name << ": crossed the wall at step " << k;
      CircleFlow f = SingleWallCircleFlow(grid, s.yaw_rad, v / d);
      for (double& x : f.flow_rad_per_s) x += noise(rng);
      const Command2D cmd = wf.Update(f);
      s = uni.Step(s, cmd.yaw_rate_rad_per_s, dt);
      if (k >= 1200) {  // after the first minute
        sd += d;
        sd2 += d * d;
        sh2 += std::pow(std::remainder(s.yaw_rad, 2 * kPi), 2);
        sw2 += cmd.yaw_rate_rad_per_s * cmd.yaw_rate_rad_per_s;
        min_d = std::min(min_d, d);
        ++n;
      }
    }
    const double mean = sd / n;
    std::printf("| %s | %.4f | %.4f | %.3f | %.2f | %.4f |\n", c.name, mean,
                std::sqrt(sd2 / n - mean * mean), min_d, std::sqrt(sh2 / n) * 180 / kPi,
                std::sqrt(sw2 / n));
    if (c.mu == MuEstimator::kModelFit && c.form == DerivativeForm::kRegularizedTan) mean_d_default = mean;
    if (c.mu == MuEstimator::kPaperCscSquared && c.form == DerivativeForm::kPaperTan) mean_d_paper = mean;
  }
  // The csc^2 bias (+6 % in mu, docs/control-2d.md) moves the vehicle out by about
  // as much; the unbiased fit holds the desired distance.
  EXPECT_NEAR(mean_d_default, 1.0, 0.01);
  EXPECT_GT(mean_d_paper, 1.03);
}

}  // namespace
}  // namespace wallflow::control
