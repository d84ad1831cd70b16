#pragma once
/// \file
/// Removing the rotational optic flow measured by a gyro, exactly through the
/// camera model (no small-angle linearisation).

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "vision/camera_model.h"
#include "vision/flow_field.h"

namespace wallflow::vision {

/// R_C1C0: takes vectors in the camera frame at the first image (C0) into the
/// camera frame at the second (C1), for a body that turns at the constant rate
/// w_WB_B (rad/s, body frame, what a gyro reports) for dt_s seconds, with the
/// camera fixed in the body by R_BC. A world-fixed direction seen along ray_C0
/// in the first image is seen along R_C1C0 ray_C0 in the second.
/// R_B0B1 = exp([w_WB_B]x dt) (body-fixed rate), R_C0C1 = R_CB R_B0B1 R_BC.
Eigen::Matrix3d RotationC1C0(const Eigen::Matrix3d& R_BC, const Eigen::Vector3d& w_WB_B,
                             double dt_s);

/// Dense derotation for one camera rig. Precomputes the ray of every pixel
/// centre; each call is one projection per pixel. Value type.
class Derotator {
 public:
  explicit Derotator(const CameraRig& rig);

  /// Rotational pixel flow (CV_32FC2, pixels per frame) of a pure rotation at
  /// w_WB_B for dt_s: RayToPixel(R_C1C0 ray(p)) - p at every pixel centre p,
  /// with the column difference of a wrapping panorama taken the short way
  /// round. NaN where there is no ray or the rotated ray leaves the image.
  cv::Mat RotationalFlow(const Eigen::Vector3d& w_WB_B, double dt_s) const;

  /// flow minus RotationalFlow(w_WB_B, dt_s); pixels where the rotational flow
  /// is undefined become invalid. Throws std::invalid_argument if flow's size is
  /// not the camera's.
  PixelFlow Derotate(const PixelFlow& flow, const Eigen::Vector3d& w_WB_B, double dt_s) const;

  const CameraRig& rig() const { return rig_; }

 private:
  CameraRig rig_;
  cv::Mat rays_C_;  ///< CV_32FC3 unit ray per pixel centre, NaN where none.
};

}  // namespace wallflow::vision
