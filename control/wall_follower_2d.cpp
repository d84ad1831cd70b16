#include "control/wall_follower_2d.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "control/frames.h"
#include "control/single_wall.h"

namespace wallflow::control {
namespace {

std::string Num(double x) {
  std::ostringstream os;
  os.precision(17);
  os << x;
  return os.str();
}

// sin and cos of every bearing of an N-point grid, computed once per N: the
// controller runs at every step of long simulations and the trig calls dominated
// its cost. Entries are never erased, so references stay valid; the lock makes the
// first use from several threads safe.
struct GridTrig {
  std::vector<double> sin_a, cos_a;
};

const GridTrig& TrigFor(const BearingGrid& grid) {
  static std::mutex mutex;
  static std::map<std::size_t, std::unique_ptr<const GridTrig>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[grid.size()];
  if (!slot) {
    auto t = std::make_unique<GridTrig>();
    t->sin_a.resize(grid.size());
    t->cos_a.resize(grid.size());
    for (std::size_t i = 0; i < grid.size(); ++i) {
      t->sin_a[i] = std::sin(grid.alpha_rad(i));
      t->cos_a[i] = std::cos(grid.alpha_rad(i));
    }
    slot = std::move(t);
  }
  return *slot;
}

void CheckFlowSizes(const CircleFlow& flow) {
  const std::size_t n = flow.grid.size();
  if (flow.flow_rad_per_s.size() != n || flow.valid.size() != n) {
    throw std::invalid_argument("circle flow: grid has " + std::to_string(n) +
                                " bearings but flow has " +
                                std::to_string(flow.flow_rad_per_s.size()) +
                                " values and " + std::to_string(flow.valid.size()) +
                                " validity flags");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (flow.valid[i] && !std::isfinite(flow.flow_rad_per_s[i])) {
      throw std::invalid_argument("circle flow: valid sample " + std::to_string(i) +
                                  " is not finite (" + Num(flow.flow_rad_per_s[i]) + ")");
    }
  }
}

void CheckSizes(const BearingGrid& grid, std::size_t a, std::size_t b, const char* what) {
  if (a != grid.size() || b != grid.size()) {
    throw std::invalid_argument(std::string(what) + ": grid has " +
                                std::to_string(grid.size()) + " bearings but inputs have " +
                                std::to_string(a) + " and " + std::to_string(b));
  }
}

// Weighted-free linear least squares y ~ sum_k c_k f_k(a) over the valid samples,
// via the normal equations (at most 3 unknowns, well scaled trig basis). Returns
// false when the valid samples do not determine the coefficients.
template <int K, typename Basis>
bool FitValid(const BearingGrid& grid, const std::vector<double>& y,
              const std::vector<std::uint8_t>& valid, Basis basis,
              Eigen::Matrix<double, K, 1>* coeff, double* min_eigenvalue = nullptr) {
  Eigen::Matrix<double, K, K> ata = Eigen::Matrix<double, K, K>::Zero();
  Eigen::Matrix<double, K, 1> aty = Eigen::Matrix<double, K, 1>::Zero();
  std::size_t n = 0;
  const GridTrig& trig = TrigFor(grid);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (!valid[i]) continue;
    const Eigen::Matrix<double, K, 1> f = basis(trig.sin_a[i], trig.cos_a[i]);
    ata.noalias() += f * f.transpose();
    aty.noalias() += f * y[i];
    ++n;
  }
  if (n < static_cast<std::size_t>(K)) return false;
  // Relative conditioning guard: the smallest eigenvalue of the Gram matrix must be
  // a non-negligible fraction of its largest, else the fit is underdetermined (e.g.
  // all valid samples at one bearing pair) and its output would be noise.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, K, K>> es(ata, Eigen::EigenvaluesOnly);
  const auto ev = es.eigenvalues();
  if (!(ev(0) > 1e-10 * ev(K - 1))) return false;
  if (min_eigenvalue) *min_eigenvalue = ev(0) * grid.step_rad();
  *coeff = ata.ldlt().solve(aty);
  return true;
}

// Bases in terms of s = sin a, c = cos a.
Eigen::Vector2d ModelBasis(double s, double c) { return {s * s, s * c}; }

Eigen::Vector3d HarmonicBasis(double s, double c) { return {1.0, c * c - s * s, 2 * s * c}; }

double Square(double x) { return x * x; }

void CheckPositive(double v, const char* name) {
  if (!std::isfinite(v) || !(v > 0.0)) {
    throw std::invalid_argument(std::string("wall follower parameter ") + name +
                                " must be finite and > 0, got " + Num(v));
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

ExtendedFlow Kappa(const CircleFlow& flow, AntipodePolicy policy, const WallBelief2D* belief) {
  CheckFlowSizes(flow);
  if (policy == AntipodePolicy::kBelievedWall && !(belief && belief->valid)) {
    policy = AntipodePolicy::kOneSided;
  }
  const BearingGrid& grid = flow.grid;
  const std::size_t n = grid.size();
  ExtendedFlow out;
  out.kappa.assign(n, 0.0);
  out.valid.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = grid.antipode(i);
    const bool vi = flow.valid[i] != 0;
    const bool vj = flow.valid[j] != 0;
    if (policy == AntipodePolicy::kRequireBoth) {
      if (vi && vj) {
        out.kappa[i] = flow.flow_rad_per_s[i] + flow.flow_rad_per_s[j];
        out.valid[i] = 1;
      }
    } else if (policy == AntipodePolicy::kBelievedWall && vi != vj) {
      // The unmeasured member k hit the believed wall iff sin(a_k + theta_b) > 0
      // (its visible arc -theta_b < a < pi - theta_b, EQUATIONS.md): then its flow
      // is unknown and the pair is dropped; otherwise it escaped and adds zero.
      const std::size_t k = vi ? j : i;
      const double a = grid.alpha_rad(k) + belief->theta_rad;
      if (!(std::sin(a) > 0.0)) {
        out.kappa[i] = vi ? flow.flow_rad_per_s[i] : flow.flow_rad_per_s[j];
        out.valid[i] = 1;
      }
    } else if (vi || vj) {
      // Summing in index order (smaller index first) makes kappa[i] and
      // kappa[antipode(i)] bitwise equal.
      const std::size_t lo = std::min(i, j), hi = std::max(i, j);
      double k = 0.0;
      if (flow.valid[lo]) k += flow.flow_rad_per_s[lo];
      if (flow.valid[hi]) k += flow.flow_rad_per_s[hi];
      out.kappa[i] = k;
      out.valid[i] = 1;
    }
  }
  if (policy != AntipodePolicy::kOneSided) {
    // Same bitwise symmetry for the two-sided sum.
    for (std::size_t i = n / 2; i < n; ++i) out.kappa[i] = out.kappa[grid.antipode(i)];
  }
  return out;
}

double EstimateMu(const BearingGrid& grid, const ExtendedFlow& kappa, MuEstimator estimator) {
  CheckSizes(grid, kappa.kappa.size(), kappa.valid.size(), "EstimateMu");
  switch (estimator) {
    case MuEstimator::kPaperCscSquared: {
      // Eq (2): mu^2 = (1/pi) int csc^2(a) kappa^2 da. On a partial mask the sum over
      // the valid samples is scaled up by N / n_valid (the fraction of the circle seen).
      double sum = 0.0;
      std::size_t n = 0;
      const GridTrig& trig = TrigFor(grid);
      for (std::size_t i = 0; i < grid.size(); ++i) {
        if (!kappa.valid[i]) continue;
        const double s = trig.sin_a[i];
        sum += kappa.kappa[i] * kappa.kappa[i] / (s * s);
        ++n;
      }
      if (n == 0) return 0.0;
      const double integral = sum * grid.step_rad() * static_cast<double>(grid.size()) /
                              static_cast<double>(n);
      return std::sqrt(integral / kPi);
    }
    case MuEstimator::kHarmonicFit: {
      // kappa = (mu/2)(cos(theta) - cos(2a + theta)): the second-harmonic amplitude
      // is mu/2.
      Eigen::Vector3d c;
      if (!FitValid<3>(grid, kappa.kappa, kappa.valid, HarmonicBasis, &c)) return 0.0;
      return 2.0 * std::hypot(c(1), c(2));
    }
    case MuEstimator::kModelFit: {
      const SingleWallFit fit = FitSingleWall(grid, kappa);
      return fit.ok ? fit.mu_per_s : 0.0;
    }
  }
  throw std::invalid_argument("EstimateMu: unknown estimator");
}

SingleWallFit FitSingleWall(const BearingGrid& grid, const ExtendedFlow& kappa) {
  CheckSizes(grid, kappa.kappa.size(), kappa.valid.size(), "FitSingleWall");
  // kappa = sin a (A sin a + B cos a), (A, B) = mu (cos theta, sin theta).
  SingleWallFit fit;
  Eigen::Vector2d c;
  double ev_min = 0.0;
  if (!FitValid<2>(grid, kappa.kappa, kappa.valid, ModelBasis, &c, &ev_min)) return fit;
  fit.ok = true;
  fit.mu_per_s = std::hypot(c(0), c(1));
  fit.theta_rad = WrapTwoPi(std::atan2(c(1), c(0)));
  // Full circle: int sin^4 = 3 pi / 4, int sin^2 cos^2 = pi / 4, int sin^3 cos = 0.
  fit.coverage = ev_min / (kPi / 4.0);
  return fit;
}

std::vector<double> ReferencePattern(const BearingGrid& grid, double theta_ref_rad) {
  // sin(a + tr) = sin a cos tr + cos a sin tr: two trig calls per pattern.
  const GridTrig& trig = TrigFor(grid);
  const double ct = std::cos(theta_ref_rad), st = std::sin(theta_ref_rad);
  std::vector<double> out(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double s = trig.sin_a[i];
    out[i] = s * (s * ct + trig.cos_a[i] * st);
  }
  return out;
}

std::vector<std::uint8_t> UsableSet(const BearingGrid& grid,
                                    const std::vector<std::uint8_t>& lambda_valid) {
  if (lambda_valid.size() != grid.size()) {
    throw std::invalid_argument("UsableSet: grid has " + std::to_string(grid.size()) +
                                " bearings but the mask has " +
                                std::to_string(lambda_valid.size()));
  }
  std::vector<std::uint8_t> delta(grid.size(), 0);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    delta[i] = (lambda_valid[i] && lambda_valid[grid.quarter(i)]) ? 1 : 0;
  }
  return delta;
}

CostAndCommand EvaluateReference(const BearingGrid& grid, const std::vector<double>& lambda,
                                 const std::vector<std::uint8_t>& lambda_valid,
                                 double theta_ref_rad, DerivativeForm form,
                                 double tan_regularization) {
  CheckSizes(grid, lambda.size(), lambda_valid.size(), "EvaluateReference");
  if (form == DerivativeForm::kRegularizedTan) {
    CheckPositive(tan_regularization, "tan_regularization");
  }
  const std::size_t n = grid.size();
  const double h = grid.step_rad();
  const std::vector<double> ref = ReferencePattern(grid, theta_ref_rad);
  const GridTrig& trig = TrigFor(grid);
  CostAndCommand out;

  if (form == DerivativeForm::kModelFit) {
    // d lambda / d theta from the single-wall fit lambda = sin a (A sin a + B cos a),
    // (A, B) = (cos theta, sin theta): sin a (A cos a - B sin a). No pi/2 partner is
    // needed, so every valid sample enters E = 1/2 int (lambda - lambda_r)^2.
    Eigen::Vector2d c;
    if (!FitValid<2>(grid, lambda, lambda_valid, ModelBasis, &c)) return out;
    double cost = 0.0, dcost = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!lambda_valid[i]) continue;
      const double s = trig.sin_a[i], co = trig.cos_a[i];
      const double dl = lambda[i] - ref[i];
      cost += dl * dl;
      dcost += dl * s * (c(0) * co - c(1) * s);
      ++out.usable;
    }
    out.cost = 0.5 * h * cost;
    out.q = -h * dcost;
    return out;
  }

  // Section 3 form on the whole circle, divided by 4: the first-quadrant pieces
  // S_a,i..S_b,i and their three quarter-turn images carry the same sum because
  // delta is invariant under quarter turns and lambda under half turns, so
  //   E  = (h/4) sum_i delta_i [Dl_i^2 + Dl_{i+N/4}^2]
  //   q  = -(h/2) sum_i delta_i [Dl_i l_{i+N/4} tan a_i - Dl_{i+N/4} l_i cot a_i]
  // With delta = 1 everywhere, E is eq (8) and q is eq (7) (docs/control-2d.md).
  const double eps2 = tan_regularization * tan_regularization;
  const bool regularize = form == DerivativeForm::kRegularizedTan;
  double cost = 0.0, dcost = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = grid.quarter(i);
    if (!(lambda_valid[i] && lambda_valid[j])) continue;
    const double s = trig.sin_a[i], co = trig.cos_a[i];
    // tan and cot; the regularised forms s c / (c^2 + eps^2), s c / (s^2 + eps^2)
    // bound the gain by 1 / (2 eps) and agree with tan, cot to relative eps^2 / c^2.
    const double t = regularize ? s * co / (co * co + eps2) : s / co;
    const double ct = regularize ? s * co / (s * s + eps2) : co / s;
    const double dli = lambda[i] - ref[i];
    const double dlj = lambda[j] - ref[j];
    cost += dli * dli + dlj * dlj;
    dcost += dli * lambda[j] * t - dlj * lambda[i] * ct;
    ++out.usable;
  }
  out.cost = 0.25 * h * cost;
  out.q = -0.5 * h * dcost;
  return out;
}

WallFollower2D::WallFollower2D(const WallFollower2DParams& params) : params_(params) {
  CheckPositive(params.mu_ref_per_s, "mu_ref_per_s");
  CheckPositive(params.gain_k_s, "gain_k_s");
  CheckPositive(params.steering_gain, "steering_gain");
  if (std::isnan(params.max_yaw_rate_rad_per_s) || !(params.max_yaw_rate_rad_per_s > 0.0)) {
    throw std::invalid_argument(
        "wall follower parameter max_yaw_rate_rad_per_s must be > 0 (may be infinite), got " +
        Num(params.max_yaw_rate_rad_per_s));
  }
  CheckPositive(params.tan_regularization, "tan_regularization");
  if (!(params.min_fit_coverage >= 0.0 && params.min_fit_coverage <= 1.0)) {
    throw std::invalid_argument(
        "wall follower parameter min_fit_coverage must be in [0, 1], got " +
        Num(params.min_fit_coverage));
  }
  for (const auto& [value, name] :
       {std::pair{params.far_fit_ratio, "far_fit_ratio"},
        std::pair{params.side_hold_coverage, "side_hold_coverage"},
        std::pair{params.belief_min_coverage, "belief_min_coverage"}}) {
    if (!(value >= 0.0 && value <= 1.0)) {
      throw std::invalid_argument(std::string("wall follower parameter ") + name +
                                  " must be in [0, 1], got " + Num(value));
    }
  }
  const BeliefFilterParams& f = params.belief_filter_params;
  CheckPositive(f.theta_sigma_rad, "belief_filter_params.theta_sigma_rad");
  CheckPositive(f.inv_mu_rel_sigma, "belief_filter_params.inv_mu_rel_sigma");
  CheckPositive(f.gate_sigmas, "belief_filter_params.gate_sigmas");
  for (const auto& [value, name] :
       {std::pair{f.theta_drift_rad_per_sqrt_s, "belief_filter_params.theta_drift_rad_per_sqrt_s"},
        std::pair{f.inv_mu_drift_s_per_sqrt_s, "belief_filter_params.inv_mu_drift_s_per_sqrt_s"}}) {
    if (!std::isfinite(value) || value < 0.0) {
      throw std::invalid_argument(std::string("wall follower parameter ") + name +
                                  " must be finite and >= 0, got " + Num(value));
    }
  }
  if (f.reset_after < 1) {
    throw std::invalid_argument(
        "wall follower parameter belief_filter_params.reset_after must be >= 1, got " +
        std::to_string(f.reset_after));
  }
  if (!(f.reset_coverage >= 0.0 && f.reset_coverage <= 1.0)) {
    throw std::invalid_argument(
        "wall follower parameter belief_filter_params.reset_coverage must be in [0, 1], got " +
        Num(f.reset_coverage));
  }
  if (!std::isfinite(params.min_mu_per_s) || params.min_mu_per_s < 0.0) {
    throw std::invalid_argument(
        "wall follower parameter min_mu_per_s must be finite and >= 0, got " +
        Num(params.min_mu_per_s));
  }
}

WallBelief2D WallFollower2D::NextBelief(const Command2D& command,
                                        const WallBelief2D& previous) const {
  if (command.held || command.far_fit || !command.flow_available || !command.fit.ok ||
      !(command.fit.mu_per_s > params_.min_mu_per_s) ||
      command.fit.coverage < params_.min_fit_coverage ||
      command.fit.coverage < params_.belief_min_coverage) {
    return previous;
  }
  WallBelief2D next{true, command.fit.theta_rad, command.fit.mu_per_s};
  next.side = command.side;
  if (!params_.belief_filter) return next;
  // The fit as a measurement of x = (theta, 1/mu), independent noises of variances
  // R = diag(sigma_theta^2, (rel 1/mu)^2) / coverage; a Kalman update of the belief.
  const BeliefFilterParams& f = params_.belief_filter_params;
  const double coverage = std::max(command.fit.coverage, 1e-6);
  const double inv_mu = 1.0 / command.fit.mu_per_s;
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
  const Eigen::Vector2d nu(WrapPi(command.fit.theta_rad - previous.theta_rad),
                           inv_mu - 1.0 / previous.mu_per_s);
  Eigen::Matrix2d s = p;  // The innovation's covariance, P + R.
  s(0, 0) += r_theta;
  s(1, 1) += r_inv_mu;
  const Eigen::Matrix2d s_inv = s.inverse();
  if (nu.dot(s_inv * nu) > Square(f.gate_sigmas)) {
    WallBelief2D kept = previous;
    if (command.fit.coverage >= f.reset_coverage) ++kept.rejected_in_a_row;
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

void WallFollower2D::Steer(const BearingGrid& grid, const ExtendedFlow& ext, WallSide side,
                           DerivativeForm form, const WallBelief2D* belief,
                           Command2D* cmd, bool close_in) const {
  if (params_.mu_estimator == MuEstimator::kModelFit) {
    const SingleWallFit used = cmd->held ? FitSingleWall(grid, ext) : cmd->fit;
    cmd->mu_per_s = used.ok ? used.mu_per_s : 0.0;
  } else {
    cmd->mu_per_s = EstimateMu(grid, ext, params_.mu_estimator);
  }

  // Reference headings (Section 4): theta_r = atan(k (mu_r - mu)) with the wall on the
  // left; its mirror image pi - theta_r with the wall on the right (reflecting the
  // body y axis maps heading theta to pi - theta, see docs/control-2d.md).
  cmd->mu_regulation_per_s = cmd->mu_per_s;
  if (params_.limit_mu_drop && belief) {
    cmd->mu_regulation_per_s = std::max(cmd->mu_per_s, belief->mu_floor_per_s);
  }
  double base =
      params_.distance_control
          ? std::atan(params_.gain_k_s * (params_.mu_ref_per_s - cmd->mu_regulation_per_s))
          : 0.0;
  if (!close_in) base = std::min(base, 0.0);
  const double theta_left = WrapTwoPi(base);
  const double theta_right = WrapTwoPi(kPi - base);
  cmd->side = side == WallSide::kRight ? WallSide::kRight : WallSide::kLeft;
  cmd->theta_ref_rad = cmd->side == WallSide::kRight ? theta_right : theta_left;
  cmd->flow_available = false;
  cmd->q = cmd->cost = cmd->yaw_rate_rad_per_s = 0.0;

  if (!std::isfinite(cmd->mu_per_s) || cmd->mu_per_s <= params_.min_mu_per_s) return;

  const double lambda_scale =
      params_.lambda_on_regulated_mu ? cmd->mu_regulation_per_s : cmd->mu_per_s;
  std::vector<double> lambda(grid.size(), 0.0);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (ext.valid[i]) lambda[i] = ext.kappa[i] / lambda_scale;
  }
  auto eval = [&](double theta_ref) {
    return EvaluateReference(grid, lambda, ext.valid, theta_ref, form,
                             params_.tan_regularization);
  };

  CostAndCommand chosen;
  if (side == WallSide::kAuto) {
    const CostAndCommand left = eval(theta_left);
    const CostAndCommand right = eval(theta_right);
    cmd->cost_left = left.cost;
    cmd->cost_right = right.cost;
    // Ties go to the left (theta_r = 0), as in the paper.
    if (right.cost < left.cost) {
      chosen = right;
      cmd->side = WallSide::kRight;
      cmd->theta_ref_rad = theta_right;
    } else {
      chosen = left;
      cmd->side = WallSide::kLeft;
      cmd->theta_ref_rad = theta_left;
    }
  } else {
    chosen = eval(cmd->theta_ref_rad);
    (cmd->side == WallSide::kLeft ? cmd->cost_left : cmd->cost_right) = chosen.cost;
  }
  if (chosen.usable == 0) return;

  cmd->flow_available = true;
  cmd->q = chosen.q;
  cmd->cost = chosen.cost;
  const double limit = params_.max_yaw_rate_rad_per_s;
  cmd->yaw_rate_rad_per_s = std::clamp(params_.steering_gain * chosen.q, -limit, limit);
}

Command2D WallFollower2D::Update(const CircleFlow& flow, const WallBelief2D* belief) const {
  Command2D cmd = UpdateOnFlow(flow, belief);
  if (params_.no_data == NoDataAction::kAwayFromBelief && !cmd.flow_available && belief &&
      belief->valid && belief->side != WallSide::kAuto) {
    // Blind: never turn toward the believed wall. Turning toward it is positive yaw with
    // it on the left, negative on the right: s * yaw_rate > 0 closes the heading on it.
    const double s = belief->side == WallSide::kLeft ? 1.0 : -1.0;
    Command2D believed;
    SteerOnBelief(flow.grid, *belief, belief->side, /*close_in=*/false, &believed);
    if (s * believed.yaw_rate_rad_per_s < 0.0) {
      cmd.q = believed.q;
      cmd.yaw_rate_rad_per_s = believed.yaw_rate_rad_per_s;
    }
    cmd.guarded = true;
  }
  return cmd;
}

Command2D WallFollower2D::UpdateOnFlow(const CircleFlow& flow, const WallBelief2D* belief) const {
  const BearingGrid& grid = flow.grid;
  const ExtendedFlow ext = Kappa(flow, params_.antipode_policy, belief);
  const std::vector<std::uint8_t> delta = UsableSet(grid, ext.valid);

  Command2D cmd;
  std::size_t n_delta = 0;
  for (auto d : delta) n_delta += d;
  cmd.usable_fraction = static_cast<double>(n_delta) / static_cast<double>(grid.size());
  cmd.fit = FitSingleWall(grid, ext);
  const bool believed = belief && belief->valid;
  // The far-wall test: the nearest surface is at most v / floor away, so a fit at
  // v / mu_fit > v / (ratio floor) is of a farther wall; the nearest is unmeasured.
  cmd.far_fit = params_.far_fit_ratio > 0.0 && believed && cmd.fit.ok &&
                cmd.fit.mu_per_s < params_.far_fit_ratio * belief->mu_floor_per_s;
  // The side the measured flow may not switch away from (a side was believed and the
  // fit is too thin or of another wall): the belief's.
  const bool keep_side = params_.side == WallSide::kAuto && believed &&
                         belief->side != WallSide::kAuto &&
                         (cmd.far_fit || cmd.fit.coverage < params_.side_hold_coverage);
  const WallSide measured_side = keep_side ? belief->side : params_.side;
  const bool hold = believed && params_.min_fit_coverage > 0.0 &&
                    cmd.fit.coverage < params_.min_fit_coverage;
  if (!hold) {
    Steer(grid, ext, measured_side, params_.derivative_form, belief, &cmd);
    if (cmd.flow_available || params_.no_data == NoDataAction::kStraight ||
        params_.no_data == NoDataAction::kAwayFromBelief) {
      return cmd;  // kAwayFromBelief: Update's guard.
    }
    if (params_.no_data == NoDataAction::kModelFit) {
      // No quarter-turn pair: the single-wall fit's derivative uses every valid sample.
      if (cmd.fit.ok) Steer(grid, ext, measured_side, DerivativeForm::kModelFit, belief, &cmd);
      return cmd;
    }
    if (!believed) return cmd;
  }
  // Too little data: the believed wall's flow on the full circle stands in, on the
  // believed side when there is one.
  SteerOnBelief(grid, *belief,
                params_.side == WallSide::kAuto && belief->side != WallSide::kAuto ? belief->side
                                                                                   : params_.side,
                /*close_in=*/true, &cmd);
  return cmd;
}

void WallFollower2D::SteerOnBelief(const BearingGrid& grid, const WallBelief2D& belief,
                                   WallSide side, bool close_in, Command2D* cmd) const {
  cmd->held = true;
  Steer(grid,
        Kappa(SingleWallCircleFlow(grid, belief.theta_rad, belief.mu_per_s),
              AntipodePolicy::kRequireBoth),
        side, params_.derivative_form, &belief, cmd, close_in);
}

}  // namespace wallflow::control
