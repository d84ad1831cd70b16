#include "render/true_flow.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "vision/motion_field.h"

namespace wallflow::render {
namespace {

void CheckInputs(const RayTable& rays, const cv::Mat& depth, const char* name) {
  if (depth.type() != CV_32FC1 || depth.rows != rays.height() || depth.cols != rays.width()) {
    throw std::invalid_argument(std::string("true flow: ") + name + " must be CV_32FC1 " +
                                std::to_string(rays.width()) + "x" + std::to_string(rays.height()) +
                                ", got " + std::to_string(depth.cols) + "x" +
                                std::to_string(depth.rows) + " type " + std::to_string(depth.type()));
  }
}

void CheckPose(const Eigen::Isometry3d& X, const char* name) {
  if (!X.matrix().allFinite()) {
    throw std::invalid_argument(std::string("true flow: pose ") + name + " is not finite");
  }
}

/// Shared per-pixel core: the point of frame 1's pixel i expressed in camera 2.
struct Motion {
  Eigen::Matrix3d R_C2C1;
  Eigen::Vector3d p_C2C1_C2;
  Eigen::Matrix3d R_WC1;
  Eigen::Vector3d p_WC1, p_WC2;
  Motion(const RayTable& rays, const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2) {
    R_WC1 = X_WB1.linear() * rays.rig().R_BC;
    const Eigen::Matrix3d R_WC2 = X_WB2.linear() * rays.rig().R_BC;
    p_WC1 = X_WB1.translation();
    p_WC2 = X_WB2.translation();
    R_C2C1 = R_WC2.transpose() * R_WC1;
    p_C2C1_C2 = R_WC2.transpose() * (p_WC1 - p_WC2);
  }
};

template <typename Visible>
vision::PixelFlow FlowCore(const RayTable& rays, const cv::Mat& depth1_m, const Motion& motion,
                           const Visible& visible) {
  const int w = rays.width(), h = rays.height();
  vision::PixelFlow out;
  out.flow_px_per_frame = cv::Mat(h, w, CV_32FC2, cv::Scalar(0.0f, 0.0f));
  out.valid = cv::Mat::zeros(h, w, CV_8UC1);
  const vision::CameraModel& cam = rays.model();
  const bool wraps = cam.wraps_horizontally();
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    for (int r = range.begin(); r != range.end(); ++r) {
      const float* d1 = depth1_m.ptr<float>(r);
      cv::Vec2f* flow = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(r);
      for (int c = 0; c < w; ++c) {
        const int i = r * w + c;
        const double range1 = d1[c];
        if (!rays.has_ray(i) || !std::isfinite(range1)) continue;
        const Eigen::Vector3d point_C1 = rays.ray_C(i).cast<double>() * range1;
        const Eigen::Vector3d point_C2 = motion.R_C2C1 * point_C1 + motion.p_C2C1_C2;
        const auto uv2 = cam.RayToPixel(point_C2);
        if (!uv2) continue;
        if (!visible(point_C1, point_C2, *uv2)) continue;
        double du = uv2->x() - (c + 0.5);
        const double dv = uv2->y() - (r + 0.5);
        if (wraps) {
          // Shortest horizontal difference on the periodic panorama.
          du -= w * std::floor(du / w + 0.5);
        }
        flow[c] = cv::Vec2f(static_cast<float>(du), static_cast<float>(dv));
        valid[c] = 255;
      }
    }
  });
  return out;
}

}  // namespace

vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const cv::Mat& depth2_m, const TrueFlowOptions& options) {
  CheckInputs(rays, depth1_m, "frame 1 depth");
  CheckInputs(rays, depth2_m, "frame 2 depth");
  CheckPose(X_WB1, "X_WB1");
  CheckPose(X_WB2, "X_WB2");
  const Motion motion(rays, X_WB1, X_WB2);
  const int w = rays.width(), h = rays.height();
  const bool wraps = rays.model().wraps_horizontally();
  const double rel = options.occlusion_rel, abs_m = options.occlusion_abs_m;
  return FlowCore(rays, depth1_m, motion,
                  [&](const Eigen::Vector3d&, const Eigen::Vector3d& point_C2, const Eigen::Vector2d& uv2) {
                    // The four pixel centres around uv2 (wrapped across a
                    // panorama's seam).
                    // At a border the pair is shifted inwards (not clamped onto
                    // one row or column) so that their spread sees the gradient.
                    int c0 = static_cast<int>(std::floor(uv2.x() - 0.5));
                    int r0 = static_cast<int>(std::floor(uv2.y() - 0.5));
                    r0 = std::clamp(r0, 0, std::max(0, h - 2));
                    if (!wraps) c0 = std::clamp(c0, 0, std::max(0, w - 2));
                    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
                    for (int dr = 0; dr < 2; ++dr) {
                      const int rr = std::min(r0 + dr, h - 1);
                      const float* d2 = depth2_m.ptr<float>(rr);
                      for (int dc = 0; dc < 2; ++dc) {
                        int cc = c0 + dc;
                        cc = wraps ? ((cc % w) + w) % w : std::min(cc, w - 1);
                        lo = std::min(lo, d2[cc]);
                        hi = std::max(hi, d2[cc]);
                      }
                    }
                    if (std::isinf(hi)) return true;  // Sky around it: nothing in front.
                    // At a border the point may lie outside the four centres, up
                    // to half a pixel beyond them: allow their spread once more.
                    const double nearer = point_C2.norm() * (1.0 - rel) - abs_m - (hi - lo);
                    return !(hi < nearer);
                  });
}

vision::PixelFlow ComputeTrueFlow(const RayTable& rays, const cv::Mat& depth1_m,
                                  const Eigen::Isometry3d& X_WB1, const Eigen::Isometry3d& X_WB2,
                                  const Scene& scene) {
  CheckInputs(rays, depth1_m, "frame 1 depth");
  CheckPose(X_WB1, "X_WB1");
  CheckPose(X_WB2, "X_WB2");
  const Motion motion(rays, X_WB1, X_WB2);
  return FlowCore(rays, depth1_m, motion,
                  [&](const Eigen::Vector3d& point_C1, const Eigen::Vector3d& point_C2,
                      const Eigen::Vector2d&) {
                    const Eigen::Vector3d p_W = motion.p_WC1 + motion.R_WC1 * point_C1;
                    const double range2 = point_C2.norm();
                    // Stop short of the surface itself: Embree's float hit point
                    // lies within ~1e-6 relative of it; 1e-4 m + 1e-4 range spares
                    // the surface but not an occluder in front.
                    const double stop = range2 - (1e-4 + 1e-4 * range2);
                    if (!(stop > 0.0)) return true;
                    const Eigen::Vector3d end = motion.p_WC2 + (p_W - motion.p_WC2) * (stop / range2);
                    return !scene.SegmentBlocked(motion.p_WC2, end);
                  });
}

cv::Mat AnalyticAngularFlow(const RayTable& rays, const cv::Mat& depth_m,
                            const Eigen::Vector3d& v_WB_B, const Eigen::Vector3d& w_WB_B) {
  CheckInputs(rays, depth_m, "depth");
  const int w = rays.width(), h = rays.height();
  cv::Mat out(h, w, CV_32FC3, cv::Scalar(0, 0, 0));
  const Eigen::Matrix3d& R_BC = rays.rig().R_BC;
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    for (int r = range.begin(); r != range.end(); ++r) {
      const float* d = depth_m.ptr<float>(r);
      cv::Vec3f* o = out.ptr<cv::Vec3f>(r);
      for (int c = 0; c < w; ++c) {
        const int i = r * w + c;
        if (!rays.has_ray(i)) continue;
        const Eigen::Vector3d ray_B = (R_BC * rays.ray_C(i).cast<double>()).normalized();
        const Eigen::Vector3d g = vision::TranslationalFlow(ray_B, d[c], v_WB_B) +
                                  vision::RotationalFlow(ray_B, w_WB_B);
        o[c] = cv::Vec3f(static_cast<float>(g.x()), static_cast<float>(g.y()), static_cast<float>(g.z()));
      }
    }
  });
  return out;
}

vision::PixelFlow AnalyticPixelFlowRate(const RayTable& rays, const cv::Mat& depth_m,
                                        const Eigen::Vector3d& v_WB_B,
                                        const Eigen::Vector3d& w_WB_B) {
  const cv::Mat g = AnalyticAngularFlow(rays, depth_m, v_WB_B, w_WB_B);
  const int w = rays.width(), h = rays.height();
  vision::PixelFlow out;
  out.flow_px_per_frame = cv::Mat(h, w, CV_32FC2, cv::Scalar(0.0f, 0.0f));
  out.valid = cv::Mat::zeros(h, w, CV_8UC1);
  const Eigen::Matrix3d R_CB = rays.rig().R_BC.transpose();
  const vision::CameraModel& cam = rays.model();
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& range) {
    for (int r = range.begin(); r != range.end(); ++r) {
      const cv::Vec3f* gi = g.ptr<cv::Vec3f>(r);
      cv::Vec2f* o = out.flow_px_per_frame.ptr<cv::Vec2f>(r);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(r);
      for (int c = 0; c < w; ++c) {
        const int i = r * w + c;
        if (!rays.has_ray(i)) continue;
        const Eigen::Vector3d ray_C = rays.ray_C(i).cast<double>().normalized();
        const Eigen::Matrix<double, 2, 3> J = cam.ProjectionJacobian(ray_C);
        if (J.isZero(0.0)) continue;
        const Eigen::Vector2d uv_rate = J * (R_CB * Eigen::Vector3d(gi[c][0], gi[c][1], gi[c][2]));
        o[c] = cv::Vec2f(static_cast<float>(uv_rate.x()), static_cast<float>(uv_rate.y()));
        valid[c] = 255;
      }
    }
  });
  return out;
}

}  // namespace wallflow::render
