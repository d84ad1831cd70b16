#pragma once
/// \file
/// The paper's 2D vehicle (EQUATIONS.md eqs (5), (6)): a unicycle at constant speed
/// along body +x, steered by its yaw rate.
///
///   x_dot = v cos(yaw),  y_dot = v sin(yaw),  yaw_dot = w
///
/// in the world frame W (Z up; yaw anticlockwise about +Z from +X_W).

#include <Eigen/Core>

namespace wallflow::control {

/// Planar pose of the body B in W: p_W = position of B's origin (m), yaw_rad in [-pi, pi).
struct UnicycleState {
  Eigen::Vector2d p_W{0, 0};
  double yaw_rad = 0;
};

class Unicycle {
 public:
  /// Throws std::invalid_argument if speed_m_per_s is negative or not finite.
  explicit Unicycle(double speed_m_per_s);

  /// Exact solution over dt_s for a yaw rate held constant over the step (zero-order
  /// hold, as a controller at a fixed rate commands it): the circular arc of radius
  /// v / w, or the straight segment when w = 0, evaluated without cancellation for
  /// small w dt (chord v dt sinc(w dt / 2) along yaw + w dt / 2). The returned yaw is
  /// wrapped into [-pi, pi). Throws std::invalid_argument if dt_s is negative or a
  /// value is not finite.
  UnicycleState Step(const UnicycleState& s, double yaw_rate_rad_per_s, double dt_s) const;

  double speed_m_per_s() const { return speed_m_per_s_; }

 private:
  double speed_m_per_s_;
};

}  // namespace wallflow::control
