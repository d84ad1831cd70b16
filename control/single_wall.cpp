#include "control/single_wall.h"

#include <cmath>

namespace wallflow::control {

double SingleWallLambda(double alpha_rad, double theta_rad) {
  return std::sin(alpha_rad) * std::sin(alpha_rad + theta_rad);
}

double SingleWallFlow(double alpha_rad, double theta_rad, double mu_per_s) {
  // The ray at bearing alpha meets the wall iff sin(alpha + theta) > 0 (it points
  // into the half-plane beyond the wall); range d / sin(alpha + theta), flow
  // v sin(alpha) / range. A ray parallel to the wall (sin = 0) escapes: zero flow.
  const double s = std::sin(alpha_rad + theta_rad);
  if (!(s > 0.0)) return 0.0;
  return mu_per_s * std::sin(alpha_rad) * s;
}

CircleFlow SingleWallCircleFlow(const BearingGrid& grid, double theta_rad, double mu_per_s) {
  CircleFlow flow(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    flow.flow_rad_per_s[i] = SingleWallFlow(grid.alpha_rad(i), theta_rad, mu_per_s);
  }
  return flow;
}

}  // namespace wallflow::control
