#include "control/wall_law_2d.h"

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

#include "control/format.h"
#include "control/frames.h"
#include "control/single_wall.h"

namespace wallflow::control {
namespace {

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
                                  " is not finite (" + ExactNumber(flow.flow_rad_per_s[i]) + ")");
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

void CheckPositive(double v, const char* name) {
  if (!std::isfinite(v) || !(v > 0.0)) {
    throw std::invalid_argument(std::string("wall follower parameter ") + name +
                                " must be finite and > 0, got " + ExactNumber(v));
  }
}

}  // namespace

ExtendedFlow Kappa(const CircleFlow& flow, AntipodePolicy policy,
                   std::optional<double> believed_theta_rad) {
  CheckFlowSizes(flow);
  if (policy == AntipodePolicy::kBelievedWall && !believed_theta_rad) {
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
      const double a = grid.alpha_rad(k) + *believed_theta_rad;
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

double UsableFraction(const BearingGrid& grid, const ExtendedFlow& kappa) {
  std::size_t n = 0;
  for (auto d : UsableSet(grid, kappa.valid)) n += d;
  return static_cast<double>(n) / static_cast<double>(grid.size());
}

WallLaw2D::WallLaw2D(const WallLaw2DParams& params) : params_(params) {
  CheckPositive(params.mu_ref_per_s, "mu_ref_per_s");
  CheckPositive(params.gain_k_s, "gain_k_s");
  CheckPositive(params.steering_gain, "steering_gain");
  if (std::isnan(params.max_yaw_rate_rad_per_s) || !(params.max_yaw_rate_rad_per_s > 0.0)) {
    throw std::invalid_argument(
        "wall follower parameter max_yaw_rate_rad_per_s must be > 0 (may be infinite), got " +
        ExactNumber(params.max_yaw_rate_rad_per_s));
  }
  CheckPositive(params.tan_regularization, "tan_regularization");
  if (!std::isfinite(params.min_mu_per_s) || params.min_mu_per_s < 0.0) {
    throw std::invalid_argument(
        "wall follower parameter min_mu_per_s must be finite and >= 0, got " +
        ExactNumber(params.min_mu_per_s));
  }
}

Command2D WallLaw2D::Update(const CircleFlow& flow, AntipodePolicy policy) const {
  const ExtendedFlow ext = Kappa(flow, policy);
  const SingleWallFit fit = FitSingleWall(flow.grid, ext);
  Command2D cmd = Steer(flow.grid, ext, fit, params_.side);
  cmd.usable_fraction = UsableFraction(flow.grid, ext);
  cmd.fit = fit;
  return cmd;
}

Command2D WallLaw2D::Steer(const BearingGrid& grid, const ExtendedFlow& ext,
                           const SingleWallFit& fit, WallSide side,
                           const LawModifiers& modifiers) const {
  Command2D cmd;
  if (params_.mu_estimator == MuEstimator::kModelFit) {
    cmd.mu_per_s = fit.ok ? fit.mu_per_s : 0.0;
  } else {
    cmd.mu_per_s = EstimateMu(grid, ext, params_.mu_estimator);
  }

  // Reference headings (Section 4): theta_r = atan(k (mu_r - mu)) with the wall on the
  // left; its mirror image pi - theta_r with the wall on the right (reflecting the
  // body y axis maps heading theta to pi - theta, see docs/control-2d.md).
  cmd.mu_regulation_per_s = modifiers.mu_floor_per_s > 0.0
                                ? std::max(cmd.mu_per_s, modifiers.mu_floor_per_s)
                                : cmd.mu_per_s;
  const double base =
      params_.distance_control
          ? std::atan(params_.gain_k_s * (params_.mu_ref_per_s - cmd.mu_regulation_per_s))
          : 0.0;
  const double theta_left = WrapTwoPi(base);
  const double theta_right = WrapTwoPi(kPi - base);
  cmd.side = side == WallSide::kRight ? WallSide::kRight : WallSide::kLeft;
  cmd.theta_ref_rad = cmd.side == WallSide::kRight ? theta_right : theta_left;

  if (!std::isfinite(cmd.mu_per_s) || cmd.mu_per_s <= params_.min_mu_per_s) return cmd;

  const double lambda_scale =
      modifiers.lambda_on_regulated_mu ? cmd.mu_regulation_per_s : cmd.mu_per_s;
  std::vector<double> lambda(grid.size(), 0.0);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (ext.valid[i]) lambda[i] = ext.kappa[i] / lambda_scale;
  }
  auto eval = [&](double theta_ref) {
    return EvaluateReference(grid, lambda, ext.valid, theta_ref, params_.derivative_form,
                             params_.tan_regularization);
  };

  CostAndCommand chosen;
  if (side == WallSide::kAuto) {
    const CostAndCommand left = eval(theta_left);
    const CostAndCommand right = eval(theta_right);
    cmd.cost_left = left.cost;
    cmd.cost_right = right.cost;
    // Ties go to the left (theta_r = 0), as in the paper.
    if (right.cost < left.cost) {
      chosen = right;
      cmd.side = WallSide::kRight;
      cmd.theta_ref_rad = theta_right;
    } else {
      chosen = left;
      cmd.side = WallSide::kLeft;
      cmd.theta_ref_rad = theta_left;
    }
  } else {
    chosen = eval(cmd.theta_ref_rad);
    (cmd.side == WallSide::kLeft ? cmd.cost_left : cmd.cost_right) = chosen.cost;
  }
  if (chosen.usable == 0) return cmd;

  cmd.flow_available = true;
  cmd.q = chosen.q;
  cmd.cost = chosen.cost;
  const double limit = params_.max_yaw_rate_rad_per_s;
  cmd.yaw_rate_rad_per_s = std::clamp(params_.steering_gain * chosen.q, -limit, limit);
  return cmd;
}

}  // namespace wallflow::control
