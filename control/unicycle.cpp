#include "control/unicycle.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "control/frames.h"

namespace wallflow::control {
namespace {

// sin(x)/x without the 0/0 at x = 0. Below |x| = 1e-4 the series' first omitted
// term (x^6/5040) is < 1e-27, far below double rounding.
double Sinc(double x) {
  if (std::abs(x) < 1e-4) {
    const double x2 = x * x;
    return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
  }
  return std::sin(x) / x;
}

}  // namespace

Unicycle::Unicycle(double speed_m_per_s) : speed_m_per_s_(speed_m_per_s) {
  if (!std::isfinite(speed_m_per_s) || speed_m_per_s < 0.0) {
    throw std::invalid_argument("unicycle speed_m_per_s must be finite and >= 0, got " +
                                std::to_string(speed_m_per_s));
  }
}

UnicycleState Unicycle::Step(const UnicycleState& s, double yaw_rate_rad_per_s,
                             double dt_s) const {
  if (!std::isfinite(dt_s) || dt_s < 0.0) {
    throw std::invalid_argument("unicycle step dt_s must be finite and >= 0, got " +
                                std::to_string(dt_s));
  }
  if (!std::isfinite(yaw_rate_rad_per_s)) {
    throw std::invalid_argument("unicycle yaw_rate_rad_per_s must be finite, got " +
                                std::to_string(yaw_rate_rad_per_s));
  }
  if (!s.p_W.allFinite() || !std::isfinite(s.yaw_rad)) {
    throw std::invalid_argument("unicycle state must be finite");
  }
  // Constant w over the step: the path is an arc of radius v/w. Its chord has
  // length 2 (v/w) sin(w dt/2) = v dt sinc(w dt/2) and points along the mean
  // heading yaw + w dt/2; this form is exact and has no cancellation as w -> 0.
  const double half_turn = 0.5 * yaw_rate_rad_per_s * dt_s;
  const double chord_m = speed_m_per_s_ * dt_s * Sinc(half_turn);
  const double mid_yaw = s.yaw_rad + half_turn;
  UnicycleState out;
  out.p_W = s.p_W + chord_m * Eigen::Vector2d(std::cos(mid_yaw), std::sin(mid_yaw));
  out.yaw_rad = WrapPi(s.yaw_rad + yaw_rate_rad_per_s * dt_s);
  return out;
}

}  // namespace wallflow::control
