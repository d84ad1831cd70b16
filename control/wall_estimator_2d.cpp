#include "control/wall_estimator_2d.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "control/format.h"
#include "control/frames.h"

namespace wallflow::control {
namespace {

double Square(double x) { return x * x; }

void CheckPositive(double v, const char* name) {
  if (!std::isfinite(v) || !(v > 0.0)) {
    throw std::invalid_argument(std::string("wall estimator parameter ") + name +
                                " must be finite and > 0, got " + ExactNumber(v));
  }
}

void CheckUnit(double v, const char* name) {
  if (!(v >= 0.0 && v <= 1.0)) {
    throw std::invalid_argument(std::string("wall estimator parameter ") + name +
                                " must be in [0, 1], got " + ExactNumber(v));
  }
}

}  // namespace

WallBelief2D PropagateBelief(const WallBelief2D& belief, double yaw_rate_rad_per_s,
                             double speed_m_per_s, double dt_s) {
  if (!belief.valid || !(belief.mu_per_s > 0.0) || !(speed_m_per_s > 0.0)) return belief;
  WallBelief2D b = belief;
  // d_dot = -v sin(theta), theta = theta0 + omega t over the step (the unicycle's
  // exact arc, control/unicycle.h): d' = d + (v / omega)(cos(theta') - cos(theta0)).
  const double d = speed_m_per_s / belief.mu_per_s;
  const double dtheta = yaw_rate_rad_per_s * dt_s;
  const double change = std::abs(dtheta) > 1e-9
                            ? speed_m_per_s / yaw_rate_rad_per_s *
                                  (std::cos(belief.theta_rad + dtheta) - std::cos(belief.theta_rad))
                            : -speed_m_per_s * std::sin(belief.theta_rad) * dt_s;
  const double d_next = std::max(1e-3, d + change);
  b.mu_per_s = speed_m_per_s / d_next;
  b.theta_rad = WrapTwoPi(belief.theta_rad + yaw_rate_rad_per_s * dt_s);
  return b;
}

WallBelief2D PropagateBelief(const WallBelief2D& belief, double yaw_rate_rad_per_s,
                             double speed_m_per_s, double dt_s, const BeliefFilterParams& noise) {
  WallBelief2D b = PropagateBelief(belief, yaw_rate_rad_per_s, speed_m_per_s, dt_s);
  if (!b.valid || !(b.theta_var_rad2 > 0.0)) return b;
  // x = (theta, 1/mu), 1/mu = d / v moving at -sin(theta): linearised over the step,
  // F = [1 0; -cos(theta) dt 1]; P' = F P F^T + Q dt.
  const double f = -std::cos(belief.theta_rad) * dt_s;
  const double ptt = belief.theta_var_rad2, pts = belief.theta_inv_mu_cov_rad_s,
               pss = belief.inv_mu_var_s2;
  b.theta_var_rad2 = ptt + Square(noise.theta_drift_rad_per_sqrt_s) * dt_s;
  b.theta_inv_mu_cov_rad_s = pts + f * ptt;
  b.inv_mu_var_s2 = pss + 2.0 * f * pts + f * f * ptt + Square(noise.inv_mu_drift_s_per_sqrt_s) * dt_s;
  return b;
}

double MuFloorAfter(double mu_per_s, double dt_s) {
  if (!(mu_per_s > 0.0) || !std::isfinite(mu_per_s)) return 0.0;
  return mu_per_s / (1.0 + mu_per_s * dt_s);
}

WallEstimator2D::WallEstimator2D(const WallEstimator2DParams& params) : params_(params) {
  CheckUnit(params.belief_min_coverage, "belief_min_coverage");
  const BeliefFilterParams& f = params.belief_filter_params;
  CheckPositive(f.theta_sigma_rad, "belief_filter_params.theta_sigma_rad");
  CheckPositive(f.inv_mu_rel_sigma, "belief_filter_params.inv_mu_rel_sigma");
  CheckPositive(f.gate_sigmas, "belief_filter_params.gate_sigmas");
  for (const auto& [value, name] :
       {std::pair{f.theta_drift_rad_per_sqrt_s, "belief_filter_params.theta_drift_rad_per_sqrt_s"},
        std::pair{f.inv_mu_drift_s_per_sqrt_s, "belief_filter_params.inv_mu_drift_s_per_sqrt_s"}}) {
    if (!std::isfinite(value) || value < 0.0) {
      throw std::invalid_argument(std::string("wall estimator parameter ") + name +
                                  " must be finite and >= 0, got " + ExactNumber(value));
    }
  }
  if (f.reset_after < 1) {
    throw std::invalid_argument(
        "wall estimator parameter belief_filter_params.reset_after must be >= 1, got " +
        std::to_string(f.reset_after));
  }
  CheckUnit(f.reset_coverage, "belief_filter_params.reset_coverage");
}

void WallEstimator2D::Predict(double measured_yaw_rate_rad_per_s, double speed_m_per_s,
                              double dt_s) {
  belief_ = PropagateBelief(belief_, measured_yaw_rate_rad_per_s, speed_m_per_s, dt_s,
                            params_.belief_filter_params);
  belief_.mu_floor_per_s = MuFloorAfter(floor_source_per_s_, dt_s);
}

void WallEstimator2D::Correct(const SingleWallFit& fit, WallSide side, bool use_fit,
                              std::optional<double> regulated_mu_per_s) {
  floor_source_per_s_ = regulated_mu_per_s ? *regulated_mu_per_s : belief_.mu_floor_per_s;
  if (use_fit) belief_ = Corrected(belief_, fit, side);
}

WallBelief2D WallEstimator2D::Corrected(const WallBelief2D& previous, const SingleWallFit& fit,
                                        WallSide side) const {
  if (!fit.ok || !(fit.mu_per_s > 0.0) || fit.coverage < params_.belief_min_coverage) {
    return previous;
  }
  WallBelief2D next{true, fit.theta_rad, fit.mu_per_s};
  next.side = side;
  if (!params_.belief_filter) return next;
  // The fit as a measurement of x = (theta, 1/mu), independent noises of variances
  // R = diag(sigma_theta^2, (rel 1/mu)^2) / coverage; a Kalman update of the belief.
  const BeliefFilterParams& f = params_.belief_filter_params;
  const double coverage = std::max(fit.coverage, 1e-6);
  const double inv_mu = 1.0 / fit.mu_per_s;
  const bool filtered = previous.valid && previous.theta_var_rad2 > 0.0 && previous.mu_per_s > 0.0;
  const double r_theta = Square(f.theta_sigma_rad) / coverage;
  // The relative noise applies to the true 1/mu: scaled by the prediction, not by the
  // fit (a fit's own value would weight low fits more and bias the mean low).
  const double r_inv_mu =
      Square(f.inv_mu_rel_sigma * (filtered ? 1.0 / previous.mu_per_s : inv_mu)) / coverage;
  const auto restart = [&] {
    next.theta_var_rad2 = r_theta;
    next.inv_mu_var_s2 = Square(f.inv_mu_rel_sigma * inv_mu) / coverage;
    return next;
  };
  if (!filtered) return restart();
  Eigen::Matrix2d p;
  p << previous.theta_var_rad2, previous.theta_inv_mu_cov_rad_s, previous.theta_inv_mu_cov_rad_s,
      previous.inv_mu_var_s2;
  const Eigen::Vector2d nu(WrapPi(fit.theta_rad - previous.theta_rad),
                           inv_mu - 1.0 / previous.mu_per_s);
  Eigen::Matrix2d s = p;  // The innovation's covariance, P + R.
  s(0, 0) += r_theta;
  s(1, 1) += r_inv_mu;
  const Eigen::Matrix2d s_inv = s.inverse();
  if (nu.dot(s_inv * nu) > Square(f.gate_sigmas)) {
    WallBelief2D kept = previous;
    if (fit.coverage >= f.reset_coverage) ++kept.rejected_in_a_row;
    // Another wall (a corner, the other side) after enough of them in a row.
    return kept.rejected_in_a_row < f.reset_after ? kept : restart();
  }
  const Eigen::Matrix2d k = p * s_inv;
  const Eigen::Vector2d x = Eigen::Vector2d(previous.theta_rad, 1.0 / previous.mu_per_s) + k * nu;
  const Eigen::Matrix2d p_next = (Eigen::Matrix2d::Identity() - k) * p;
  next.theta_rad = WrapTwoPi(x(0));
  next.mu_per_s = 1.0 / std::max(x(1), 1e-9);
  next.theta_var_rad2 = p_next(0, 0);
  next.theta_inv_mu_cov_rad_s = 0.5 * (p_next(0, 1) + p_next(1, 0));
  next.inv_mu_var_s2 = p_next(1, 1);
  return next;
}

}  // namespace wallflow::control
