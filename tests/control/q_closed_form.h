#pragma once
// The paper's eq (7) in closed form for the ideal single wall on the full circle
// (docs/control-2d.md): q = (pi/4) [sin 2t + 2 sin(tr - t) - sin(tr + t)], the
// independent reference of the 2D law's tests.

#include <cmath>
#include <numbers>

namespace wallflow::control::testing {

inline double QClosedForm(double theta, double theta_ref) {
  return std::numbers::pi / 4 *
         (std::sin(2 * theta) + 2 * std::sin(theta_ref - theta) - std::sin(theta_ref + theta));
}

}  // namespace wallflow::control::testing
