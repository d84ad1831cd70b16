#pragma once
/// \file
/// Ground-truth optic flow: the pixel displacement of each surface point seen
/// in frame 1 into frame 2 through the camera model, and the analytic angular
/// flow of a body velocity (vision/motion_field.h, the one implementation).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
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
  /// Panoramas: run the occlusion pass with AVX2 where the CPU has it (the
  /// same bits as the portable pass, tested); false forces the portable one.
  bool simd = true;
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

/// The same into `out`, reusing its images when they have the right size and
/// type (every pixel is written). For equirect and cylinder cameras the
/// projection runs in float with Atan2Fast on angle differences (see
/// docs/rendering.md; ~1e-7 relative of the motion); other models use
/// CameraModel::RayToPixel in double.
void ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m, const Eigen::Isometry3d& X_WB1,
                     const Eigen::Isometry3d& X_WB2, const cv::Mat& depth2_m, vision::PixelFlow& out,
                     const TrueFlowOptions& options = {});

/// As above, but occlusion in frame 2 is decided exactly by casting the segment
/// from camera 2 to the point against the scene (no depth image of frame 2).
vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const Scene& scene);

/// atan2(y, x) in float, |error| < 3.5e-7 rad (a minimax polynomial on [0, 1]
/// and octant folding; exact 0 for y = 0, x > 0; atan2(0, 0) = 0). For the
/// panoramic true flow; tested against std::atan2.
inline float Atan2Fast(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float hi = std::max(ax, ay), lo = std::min(ax, ay);
  // Branch-free (selects only), so that loops calling it vectorise; lo = 0
  // whenever hi = 0.
  const float a = lo / std::max(hi, std::numeric_limits<float>::min());  // [0, 1]
  // atan on [0, 1]: SLEEF's single-precision minimax polynomial (xatanf),
  // |error| < 1.1e-7 rad.
  const float t = a * a;
  float u = 0.00282363896258175373077393f;
  u = u * t - 0.0159569028764963150024414f;
  u = u * t + 0.0425049886107444763183594f;
  u = u * t - 0.0748900920152664184570312f;
  u = u * t + 0.106347933411598205566406f;
  u = u * t - 0.142027363181114196777344f;
  u = u * t + 0.199926957488059997558594f;
  u = u * t - 0.333331018686294555664062f;
  float angle = a + a * (t * u);
  // pi/2 and pi as float plus their rounding errors (Cody-Waite), so the
  // constants add no error of their own.
  constexpr float kHalfPiHi = 1.57079637050628662109f, kHalfPiLo = -4.37113900018624283e-8f;
  constexpr float kPiHi = 3.14159274101257324219f, kPiLo = -8.74227800037248566e-8f;
  const float steep = (kHalfPiHi - angle) + kHalfPiLo;
  angle = ay > ax ? steep : angle;
  const float back = (kPiHi - angle) + kPiLo;
  angle = x < 0.0f ? back : angle;
  return y < 0.0f ? -angle : angle;
}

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
