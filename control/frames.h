#pragma once
/// \file
/// The project's frames and angle conventions, defined once.
///
/// - W: world frame, Z up. Positions p_W in metres.
/// - B: body frame, FLU (x forward, y left, z up). The 2D vehicle's velocity is along +x_B.
/// - C: a camera frame, placed in the body by R_BC (identity for panoramas).
/// - Bearing alpha: azimuth in the body's horizontal (x_B, y_B) plane, measured
///   anticlockwise (about +z_B) from +x_B, in radians. alpha = pi/2 looks left.
///   theta_r = 0 therefore follows a wall on the left, as in the paper.
/// - Elevation beta: angle above the horizontal plane, in [-pi/2, pi/2].
///   ray_B(alpha, beta) = (cos beta cos alpha, cos beta sin alpha, sin beta).
/// - Scalar flow on the circle: d(alpha)/dt of a world point, rad/s, anticlockwise positive.
///   A pure yaw rate w_WB_B.z() = w gives flow -w at every bearing.
///
/// Names follow Drake's monogram notation: R_WB rotates body vectors into world,
/// p_WB is the body origin in world, X_WB the pose, w_WB_B the angular velocity of
/// B in W expressed in B (what a gyro reports).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace wallflow {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// Wraps an angle into [0, 2 pi).
inline double WrapTwoPi(double angle_rad) {
  double a = std::fmod(angle_rad, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  return a >= kTwoPi ? 0.0 : a;
}

/// Wraps an angle into [-pi, pi).
inline double WrapPi(double angle_rad) { return WrapTwoPi(angle_rad + kPi) - kPi; }

/// Unit ray in the body frame for azimuth alpha and elevation beta (radians).
inline Eigen::Vector3d RayFromAzimuthElevation(double alpha_rad, double beta_rad) {
  const double cb = std::cos(beta_rad);
  return {cb * std::cos(alpha_rad), cb * std::sin(alpha_rad), std::sin(beta_rad)};
}

/// R_WB from yaw (about +Z_W), pitch (positive nose up) and roll (about +x_B,
/// positive right side down): R_WB = Rz(yaw) Ry(-pitch) Rx(roll). The command
/// line's poses, the renderer's BodyPose and the 3D vehicle use it.
inline Eigen::Matrix3d RotationFromYawPitchRoll(double yaw_rad, double pitch_rad, double roll_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace wallflow
