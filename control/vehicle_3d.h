#pragma once
/// \file
/// A 3D non-holonomic vehicle: a body flying at constant speed along its +x_B axis,
/// steered by a yaw rate (about the world vertical) and a pitch rate, never rolling.
///
///   p_dot_W   = v (cos(pitch) cos(yaw), cos(pitch) sin(yaw), sin(pitch))
///   yaw_dot   = u_yaw,    pitch_dot = u_pitch,    R_WB = R_z(yaw) R_y(-pitch)
///
/// in the world frame W (Z up); yaw anticlockwise about +Z_W from +X_W, pitch positive
/// nose up. The paper's Section 5 vehicle, xi_dot = v (cos theta_p cos psi_p, sin
/// theta_p, -cos theta_p sin psi_p) with theta_p_dot = q and psi_p held, is this model
/// flown level (pitch = 0, u_pitch = 0) past a plane whose normal is tilted by psi out
/// of the horizontal: the project's heading theta is then the yaw relative to the
/// plane's horizontal trace (control/single_plane.h gives the mapping, and
/// docs/paper-3d.md shows both give the same distance rate v cos psi sin theta).

#include <Eigen/Core>

namespace wallflow::control {

/// Pose of the body B in W: position of B's origin (m), yaw and pitch (rad).
struct Vehicle3DState {
  Eigen::Vector3d p_W{0, 0, 0};
  double yaw_rad = 0;    ///< wrapped into [-pi, pi)
  double pitch_rad = 0;  ///< not wrapped; |pitch| < pi/2 for a meaningful flight
};

/// Rates held constant over a step (zero-order hold).
struct Vehicle3DInput {
  double yaw_rate_rad_per_s = 0;
  double pitch_rate_rad_per_s = 0;
};

class Vehicle3D {
 public:
  /// Throws std::invalid_argument if speed_m_per_s is negative or not finite.
  explicit Vehicle3D(double speed_m_per_s);

  /// Exact solution over dt_s for constant rates: with yaw(t) = y0 + a t and pitch(t)
  /// = p0 + b t, each velocity component is a sum of cosines or sines of linear
  /// functions of t (product-to-sum), integrated in closed form without cancellation
  /// for small rates (sinc forms). Throws std::invalid_argument if dt_s < 0 or a
  /// value is not finite.
  Vehicle3DState Step(const Vehicle3DState& s, const Vehicle3DInput& u, double dt_s) const;

  /// R_WB = R_z(yaw) R_y(-pitch): body x forward (along the velocity), y left, z up.
  static Eigen::Matrix3d Orientation_WB(const Vehicle3DState& s);
  /// Velocity of B in W (m/s).
  Eigen::Vector3d Velocity_W(const Vehicle3DState& s) const;

  double speed_m_per_s() const { return speed_m_per_s_; }

 private:
  double speed_m_per_s_;
};

}  // namespace wallflow::control
