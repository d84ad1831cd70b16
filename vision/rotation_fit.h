#pragma once
/// \file
/// The rotation a frame pair's dense flow shows, fitted by least squares with
/// the translation's direction eliminated: what the gyro is compared with, to
/// find the gyro-to-video time offset (vision/time_offset.h) and to measure
/// how much derotation removed.

#include <Eigen/Core>
#include <cstddef>

#include "vision/camera_model.h"
#include "vision/flow_estimator.h"

namespace wallflow::vision {

/// A frame pair's least-squares rotation fit, with the translation's
/// direction eliminated. For a rigid scene and a body turning at w and moving
/// along v (C frame), a world point seen along unit ray r0 at the first frame
/// is seen along r1 with d = r1 - r0 ~ dt (r0 x w) + u, where the translational
/// part u lies in the plane of r0 and v whatever the depth. So across that
/// plane, along n = unit(r0 x v), only rotation moves the point:
/// n . d = dt (n x r0) . w. Over the grid's samples, with v fitted too
/// (alternating), J(w) = sum (n . d - dt (n x r0) . w)^2 = c - 2 b.w + w'Hw
/// (rad^2): w_fit = H^-1 b is the rotation the flow shows, J(0) = c the flow
/// energy only a rotation can explain, and J(w_gyro) / c what the gyro leaves
/// unexplained. Samples more than 3 median residuals off (moving objects, flow
/// errors) are dropped and the fit repeated. Linearised in w dt (second-order
/// terms ~ (w dt)^2, 3e-4 rad at 0.5 rad/s and 30 fps).
struct RotationFit {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double c = 0.0;
  std::size_t samples = 0;
  Eigen::Vector3d w_fit_C = Eigen::Vector3d::Zero();  ///< rad/s; zero if too few samples.
  Eigen::Vector3d v_dir_C = Eigen::Vector3d::UnitX();  ///< Fitted translation direction (unit, sign arbitrary).
  bool ok = false;                                    ///< At least 50 samples and H invertible.
  double J(const Eigen::Vector3d& w_C) const { return c - 2.0 * b.dot(w_C) + w_C.dot(H * w_C); }
};

/// Fits the rotation of one frame pair from its pixel flow (grid step step_px).
RotationFit FitRotation(const CameraModel& camera, const PixelFlow& flow, double dt_s,
                        int step_px);

}  // namespace wallflow::vision
