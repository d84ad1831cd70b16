#include "vision/derotation.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace wallflow::vision {

Eigen::Matrix3d RotationC1C0(const Eigen::Matrix3d& R_BC, const Eigen::Vector3d& w_WB_B,
                             double dt_s) {
  const double angle = w_WB_B.norm() * dt_s;
  Eigen::Matrix3d R_B0B1 = Eigen::Matrix3d::Identity();
  if (angle != 0.0) R_B0B1 = Eigen::AngleAxisd(angle, w_WB_B.normalized()).toRotationMatrix();
  const Eigen::Matrix3d R_C0C1 = R_BC.transpose() * R_B0B1 * R_BC;
  return R_C0C1.transpose();
}

Derotator::Derotator(const CameraRig& rig) : rig_(rig) {
  const CameraModel& cam = rig_.model;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  rays_C_ = cv::Mat(cam.height(), cam.width(), CV_32FC3);
  for (int r = 0; r < cam.height(); ++r) {
    auto* row = rays_C_.ptr<cv::Vec3f>(r);
    for (int c = 0; c < cam.width(); ++c) {
      const auto ray = cam.PixelToRay(Eigen::Vector2d(c + 0.5, r + 0.5));
      row[c] = ray ? cv::Vec3f(float(ray->x()), float(ray->y()), float(ray->z()))
                   : cv::Vec3f(nan, nan, nan);
    }
  }
}

cv::Mat Derotator::RotationalFlow(const Eigen::Vector3d& w_WB_B, double dt_s) const {
  const CameraModel& cam = rig_.model;
  const Eigen::Matrix3d R_C1C0 = RotationC1C0(rig_.R_BC, w_WB_B, dt_s);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const double w = cam.width();
  const bool wraps = cam.wraps_horizontally();
  cv::Mat out(cam.height(), cam.width(), CV_32FC2);
  for (int r = 0; r < cam.height(); ++r) {
    const auto* rays = rays_C_.ptr<cv::Vec3f>(r);
    auto* f = out.ptr<cv::Vec2f>(r);
    for (int c = 0; c < cam.width(); ++c) {
      f[c] = cv::Vec2f(nan, nan);
      if (std::isnan(rays[c][0])) continue;
      const Eigen::Vector3d ray_C0(rays[c][0], rays[c][1], rays[c][2]);
      const auto uv1 = cam.RayToPixel(R_C1C0 * ray_C0);
      if (!uv1) continue;
      double du = uv1->x() - (c + 0.5);
      if (wraps) du -= w * std::round(du / w);
      f[c] = cv::Vec2f(float(du), float(uv1->y() - (r + 0.5)));
    }
  }
  return out;
}

PixelFlow Derotator::Derotate(const PixelFlow& flow, const Eigen::Vector3d& w_WB_B,
                              double dt_s) const {
  const CameraModel& cam = rig_.model;
  if (flow.width() != cam.width() || flow.height() != cam.height()) {
    throw std::invalid_argument("derotation: flow is " + std::to_string(flow.width()) + "x" +
                                std::to_string(flow.height()) + " but camera " + cam.spec() +
                                " is " + std::to_string(cam.width()) + "x" +
                                std::to_string(cam.height()));
  }
  const cv::Mat rot = RotationalFlow(w_WB_B, dt_s);
  PixelFlow out;
  out.flow_px_per_frame = flow.flow_px_per_frame - rot;
  out.valid = flow.valid.clone();
  for (int r = 0; r < rot.rows; ++r) {
    const auto* f = rot.ptr<cv::Vec2f>(r);
    auto* v = out.valid.ptr<std::uint8_t>(r);
    for (int c = 0; c < rot.cols; ++c) {
      if (std::isnan(f[c][0])) v[c] = 0;
    }
  }
  return out;
}

}  // namespace wallflow::vision
