#pragma once
/// \file
/// Ground-truth optic flow: the pixel displacement of each surface point seen
/// in frame 1 into frame 2 through the camera model, and the analytic angular
/// flow of a body velocity (vision/motion_field.h, the one implementation).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "render/renderer.h"
#include "render/scene.h"
#include "vision/flow_field.h"

namespace wallflow::render {

struct TrueFlowOptions {
  /// Occlusion test against frame 2's depth: the point (range r2 from camera 2)
  /// is occluded only if all four depth pixels around its image point in frame 2
  /// are nearer than r2 (1 - rel) - abs - spread, spread = the range of those
  /// four depths (for a point beyond the outermost centres at an image border).
  /// Taking the farthest of the four covers
  /// the depth change across a pixel on surfaces seen at grazing incidence
  /// (where one pixel can span metres of range); the price is that points within
  /// a pixel of an occluding edge count as visible.
  double occlusion_rel = 0.01;
  double occlusion_abs_m = 0.005;
};

/// Forward flow from frame 1 (body pose X_WB1, range image depth1_m of the
/// camera `rays`) to frame 2 (X_WB2), in pixels of frame 1's grid, as
/// vision::PixelFlow. For a panorama du is the shortest horizontal difference,
/// in [-W/2, W/2). Invalid where frame 1's ray hits nothing, the point leaves
/// camera 2's image, or it is occluded in frame 2 (judged against depth2_m, the
/// range image at X_WB2, see TrueFlowOptions). Invalid flow values are 0.
/// Throws std::invalid_argument on mismatched image sizes or a non-finite pose.
vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const cv::Mat& depth2_m, const TrueFlowOptions& options = {});

/// As above, but occlusion in frame 2 is decided exactly by casting the segment
/// from camera 2 to the point against the scene (no depth image of frame 2).
vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const Scene& scene);

/// Analytic angular flow dg/dt (rad/s) of each pixel's ray in the body frame B,
/// for a body with velocity v_WB_B (m/s) and angular velocity w_WB_B (rad/s),
/// from the range image: vision::TranslationalFlow + vision::RotationalFlow.
/// CV_32FC3 (x_B, y_B, z_B); zero where the pixel has no ray. Misses (+inf)
/// carry only the rotational part.
cv::Mat AnalyticAngularFlow(const RayTable& rays, const cv::Mat& depth_m,
                            const Eigen::Vector3d& v_WB_B, const Eigen::Vector3d& w_WB_B);

/// The same motion field as image velocity in pixels per second:
/// du/dt = J(ray_C) R_CB dg_B/dt with J the camera's ProjectionJacobian.
/// Valid where the pixel has a ray and J is defined (not at a panorama's poles);
/// misses are valid (rotational flow only).
vision::PixelFlow AnalyticPixelFlowRate(const RayTable& rays, const cv::Mat& depth_m,
                                        const Eigen::Vector3d& v_WB_B,
                                        const Eigen::Vector3d& w_WB_B);

}  // namespace wallflow::render
