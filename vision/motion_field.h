#pragma once
/// \file
/// The analytic motion field on the viewing sphere: how the direction to a
/// world-fixed point changes for a moving, rotating body. One implementation,
/// shared by the ideal sensors, the renderer's ground truth and derotation.
///
/// For a unit ray g_B (body frame) that meets a static surface at range r, a
/// body translating with velocity v_WB_B and rotating with w_WB_B sees
///
///   dg/dt = -(v - (v . g) g) / r  -  w x g        (rad/s, tangent to the sphere)
///
/// The first term is the translational flow, the second the rotational flow.
/// On the horizontal circle (g = (cos a, sin a, 0)) the scalar anticlockwise
/// flow is d(alpha)/dt = dg/dt . (-sin a, cos a, 0): for v along +x this is
/// v sin(a) / r, and a pure yaw rate w gives -w.

#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace wallflow::vision {

/// Translational part of dg/dt, rad/s. A ray that meets nothing (range = +inf)
/// has zero translational flow.
inline Eigen::Vector3d TranslationalFlow(const Eigen::Vector3d& ray_B, double range_m,
                                         const Eigen::Vector3d& v_WB_B) {
  if (!(range_m < std::numeric_limits<double>::infinity())) return Eigen::Vector3d::Zero();
  return -(v_WB_B - v_WB_B.dot(ray_B) * ray_B) / range_m;
}

/// Rotational part of dg/dt, rad/s: -w x g. Independent of range.
inline Eigen::Vector3d RotationalFlow(const Eigen::Vector3d& ray_B, const Eigen::Vector3d& w_WB_B) {
  return -w_WB_B.cross(ray_B);
}

/// Unit tangent of increasing azimuth at azimuth alpha (horizontal): (-sin a, cos a, 0).
inline Eigen::Vector3d AzimuthTangent(double alpha_rad) {
  return {-std::sin(alpha_rad), std::cos(alpha_rad), 0.0};
}

/// Unit tangent of increasing elevation at (alpha, beta).
inline Eigen::Vector3d ElevationTangent(double alpha_rad, double beta_rad) {
  const double sb = std::sin(beta_rad);
  return {-sb * std::cos(alpha_rad), -sb * std::sin(alpha_rad), std::cos(beta_rad)};
}

/// d(alpha)/dt for a horizontal ray at azimuth alpha, from the tangent flow dg/dt.
inline double AzimuthalRate(const Eigen::Vector3d& dg_dt, double alpha_rad) {
  return dg_dt.dot(AzimuthTangent(alpha_rad));
}

}  // namespace wallflow::vision
