#include "control/qcurve.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "control/format.h"
#include "control/frames.h"
#include "control/single_wall.h"

namespace wallflow::control {
namespace {

// Brent's method on [a, b] with f(a) f(b) < 0 (Brent 1973, as in Numerical Recipes'
// zbrent): bisection safeguarded inverse quadratic interpolation.
double Brent(const std::function<double(double)>& f, double a, double b, double fa, double fb) {
  constexpr double kTol = 1e-14;
  constexpr int kMaxIter = 200;
  double c = b, fc = fb, d = b - a, e = d;
  for (int it = 0; it < kMaxIter; ++it) {
    if ((fb > 0 && fc > 0) || (fb < 0 && fc < 0)) {
      c = a;
      fc = fa;
      e = d = b - a;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double tol1 = 2.0 * std::numeric_limits<double>::epsilon() * std::abs(b) + 0.5 * kTol;
    const double xm = 0.5 * (c - b);
    if (std::abs(xm) <= tol1 || fb == 0.0) return b;
    if (std::abs(e) >= tol1 && std::abs(fa) > std::abs(fb)) {
      const double s = fb / fa;
      double p, q;
      if (a == c) {
        p = 2.0 * xm * s;
        q = 1.0 - s;
      } else {
        const double qq = fa / fc, r = fb / fc;
        p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
        q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0) q = -q;
      p = std::abs(p);
      const double min1 = 3.0 * xm * q - std::abs(tol1 * q);
      const double min2 = std::abs(e * q);
      if (2.0 * p < std::min(min1, min2)) {
        e = d;
        d = p / q;
      } else {
        d = xm;
        e = d;
      }
    } else {
      d = xm;
      e = d;
    }
    a = b;
    fa = fb;
    b += std::abs(d) > tol1 ? d : (xm > 0 ? tol1 : -tol1);
    fb = f(b);
  }
  return b;
}

double CircularDistance(double a, double b) {
  const double d = WrapTwoPi(a - b);
  return std::min(d, kTwoPi - d);
}

std::vector<std::uint8_t> SymmetricMask(const BearingGrid& grid,
                                        const std::vector<std::uint8_t>& flow_mask) {
  const std::size_t n = grid.size();
  if (flow_mask.empty()) return std::vector<std::uint8_t>(n, 1);
  if (flow_mask.size() != n) {
    throw std::invalid_argument("flow mask has " + std::to_string(flow_mask.size()) +
                                " entries but the grid has " + std::to_string(n) + " bearings");
  }
  std::vector<std::uint8_t> valid(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    valid[i] = (flow_mask[i] || flow_mask[grid.antipode(i)]) ? 1 : 0;
  }
  return valid;
}

CostAndCommand SingleWall(const BearingGrid& grid, double theta_rad, double theta_ref_rad,
                          const std::vector<std::uint8_t>& flow_mask,
                          const SingleWallQOptions& options) {
  const std::vector<std::uint8_t> valid = SymmetricMask(grid, flow_mask);
  std::vector<double> lambda(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    lambda[i] = SingleWallLambda(grid.alpha_rad(i), theta_rad);
  }
  return EvaluateReference(grid, lambda, valid, theta_ref_rad, options.derivative_form,
                           options.tan_regularization);
}

}  // namespace

std::vector<std::uint8_t> MaskFromRanges(const BearingGrid& grid,
                                         const std::vector<std::pair<double, double>>& ranges_rad) {
  std::vector<std::uint8_t> mask(grid.size(), 0);
  for (const auto& [lo, hi] : ranges_rad) {
    if (!std::isfinite(lo) || !std::isfinite(hi)) {
      throw std::invalid_argument("mask range bounds must be finite, got " + ExactNumber(lo) + ":" +
                                  ExactNumber(hi));
    }
    const bool full = hi - lo >= kTwoPi;
    const double width = WrapTwoPi(hi - lo);
    for (std::size_t i = 0; i < grid.size(); ++i) {
      if (full || WrapTwoPi(grid.alpha_rad(i) - lo) <= width) mask[i] = 1;
    }
  }
  return mask;
}

std::vector<Equilibrium> FindEquilibria(const std::function<double(double)>& q_of_theta,
                                        int n_scan) {
  if (n_scan < 8) {
    throw std::invalid_argument("FindEquilibria: n_scan must be >= 8, got " +
                                std::to_string(n_scan));
  }
  const std::size_t n = static_cast<std::size_t>(n_scan);
  std::vector<double> theta(n + 1), q(n + 1);
  double scale = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    theta[j] = kTwoPi * static_cast<double>(j) / static_cast<double>(n);
    q[j] = q_of_theta(theta[j]);
    scale = std::max(scale, std::abs(q[j]));
  }
  theta[n] = kTwoPi;
  q[n] = q[0];  // periodic
  std::vector<Equilibrium> out;
  if (!(scale > 0.0)) return out;
  // A refined sign change whose |q| is not small relative to the curve is a jump.
  const double jump_tol = 1e-6 * scale;
  // Central-difference step for the slope: truncation ~h^2 |q'''|/6 ~ 1e-12 relative,
  // rounding ~eps |q| / h ~ 1e-10 relative.
  constexpr double kSlopeStep = 1e-6;
  std::vector<double> roots;
  for (std::size_t j = 0; j < n; ++j) {
    if (q[j] == 0.0) {
      roots.push_back(theta[j]);
    } else if ((q[j] < 0.0) != (q[j + 1] < 0.0) && q[j + 1] != 0.0) {
      const double r = Brent(q_of_theta, theta[j], theta[j + 1], q[j], q[j + 1]);
      if (std::abs(q_of_theta(r)) <= jump_tol) roots.push_back(WrapTwoPi(r));
    }
  }
  std::sort(roots.begin(), roots.end());
  for (double r : roots) {
    if (!out.empty() && CircularDistance(r, out.back().theta_rad) < 1e-9) continue;
    if (!out.empty() && CircularDistance(r, out.front().theta_rad) < 1e-9) continue;
    const double slope =
        (q_of_theta(r + kSlopeStep) - q_of_theta(r - kSlopeStep)) / (2.0 * kSlopeStep);
    out.push_back({r, slope, slope < 0.0});
  }
  return out;
}

Basin BasinOfAttraction(const std::vector<Equilibrium>& eq, double theta_ref_rad) {
  if (!std::isfinite(theta_ref_rad)) {
    throw std::invalid_argument("BasinOfAttraction: theta_ref must be finite, got " +
                                ExactNumber(theta_ref_rad));
  }
  const double tr = WrapTwoPi(theta_ref_rad);
  bool found = false;
  for (const auto& e : eq) {
    if (e.stable && CircularDistance(e.theta_rad, tr) < 1e-6) found = true;
  }
  if (!found) {
    throw std::invalid_argument("BasinOfAttraction: theta_ref " + ExactNumber(tr) +
                                " rad is not a stable equilibrium of q");
  }
  double up = kTwoPi, down = kTwoPi;
  bool any_unstable = false;
  for (const auto& e : eq) {
    if (e.stable) continue;
    any_unstable = true;
    up = std::min(up, WrapTwoPi(e.theta_rad - tr));
    down = std::min(down, WrapTwoPi(tr - e.theta_rad));
  }
  if (!any_unstable) return {tr - kPi, tr + kPi};
  return {tr - down, tr + up};
}

double QForSingleWall(const BearingGrid& grid, double theta_rad, double theta_ref_rad,
                      const std::vector<std::uint8_t>& flow_mask,
                      const SingleWallQOptions& options) {
  return SingleWall(grid, theta_rad, theta_ref_rad, flow_mask, options).q;
}

double CostForSingleWall(const BearingGrid& grid, double theta_rad, double theta_ref_rad,
                         const std::vector<std::uint8_t>& flow_mask,
                         const SingleWallQOptions& options) {
  return SingleWall(grid, theta_rad, theta_ref_rad, flow_mask, options).cost;
}

}  // namespace wallflow::control
