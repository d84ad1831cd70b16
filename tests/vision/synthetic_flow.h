#pragma once
// Synthetic pixel flow for tests, made without the vision code under test:
// the exact image motion of world points, projected through the camera model,
// with the rotation built by OpenCV's Rodrigues formula (independent of
// vision/derotation.cpp's Eigen AngleAxis).
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "vision/camera_model.h"
#include "vision/flow_field.h"

namespace wallflow::vision::testing {

/// R_B1B0 of a body turning at w_WB_B for dt (body-fixed rate), via cv::Rodrigues.
inline Eigen::Matrix3d RodriguesR_B1B0(const Eigen::Vector3d& w_WB_B, double dt_s) {
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << w_WB_B.x() * dt_s, w_WB_B.y() * dt_s,
                  w_WB_B.z() * dt_s);
  cv::Mat R;
  cv::Rodrigues(rvec, R);  // R_B0B1
  Eigen::Matrix3d R_B0B1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R_B0B1(i, j) = R.at<double>(i, j);
  return R_B0B1.transpose();
}

/// The scene: a vertical infinite wall y_B = +wall_distance (on the left), an
/// empty sky elsewhere (range +inf). range_m(g) of a unit body ray.
inline double LeftWallRange(const Eigen::Vector3d& g_B, double wall_distance_m) {
  return g_B.y() > 1e-9 ? wall_distance_m / g_B.y() : std::numeric_limits<double>::infinity();
}

/// The flow of a motion given by where each pixel's point goes: end(uv0, ray_C)
/// is the point's pixel in the second frame for the pixel centre uv0 seeing it
/// along ray_C, or nullopt (the pixel is invalid). Pixels without a ray are
/// invalid; a wrapping panorama's column difference is taken the short way.
template <typename EndPixel>
PixelFlow FlowFromEndPixels(const CameraModel& cam, const EndPixel& end) {
  PixelFlow f;
  f.flow_px_per_frame = cv::Mat(cam.height(), cam.width(), CV_32FC2, cv::Scalar(0, 0));
  f.valid = cv::Mat(cam.height(), cam.width(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < cam.height(); ++r) {
    for (int c = 0; c < cam.width(); ++c) {
      const Eigen::Vector2d uv0(c + 0.5, r + 0.5);
      const auto g_C = cam.PixelToRay(uv0);
      if (!g_C) continue;
      const std::optional<Eigen::Vector2d> uv1 = end(uv0, *g_C);
      if (!uv1) continue;
      double du = uv1->x() - uv0.x();
      if (cam.wraps_horizontally()) du -= cam.width() * std::round(du / cam.width());
      f.flow_px_per_frame.at<cv::Vec2f>(r, c) = cv::Vec2f(float(du), float(uv1->y() - uv0.y()));
      f.valid.at<std::uint8_t>(r, c) = 255;
    }
  }
  return f;
}

/// Exact pixel flow of the left wall for a body that moves by v_WB_B dt (in B0)
/// and turns by w_WB_B dt. Pixels that see the sky are invalid when
/// sky_invalid (as a texture test would mark them), else they carry the pure
/// rotational flow of points at infinity. Pixels without a ray, or whose point
/// leaves the image, are invalid.
inline PixelFlow LeftWallFlow(const CameraRig& rig, double wall_distance_m,
                              const Eigen::Vector3d& v_WB_B, const Eigen::Vector3d& w_WB_B,
                              double dt_s, bool sky_invalid = true) {
  const Eigen::Matrix3d R_B1B0 = RodriguesR_B1B0(w_WB_B, dt_s);
  const Eigen::Matrix3d R_CB = rig.R_BC.transpose();
  return FlowFromEndPixels(rig.model, [&](const Eigen::Vector2d&,
                                          const Eigen::Vector3d& g_C) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector3d g_B = rig.R_BC * g_C;
    const double range = LeftWallRange(g_B, wall_distance_m);
    if (!std::isfinite(range) && sky_invalid) return std::nullopt;
    const Eigen::Vector3d point_B0 = std::isfinite(range) ? Eigen::Vector3d(range * g_B - v_WB_B * dt_s) : g_B;
    const Eigen::Vector3d dir_B1 = R_B1B0 * point_B0;
    return rig.model.RayToPixel(R_CB * dir_B1);
  });
}

/// R_BC of a camera whose optical axis +x_C looks along body +y (left),
/// tilted 10 degrees down; columns are x_C, y_C, z_C expressed in B.
inline Eigen::Matrix3d LeftLookingR_BC() {
  const double tilt = 10.0 * std::acos(-1.0) / 180.0;
  Eigen::Matrix3d R_BC;
  R_BC.col(0) = Eigen::Vector3d(0, std::cos(tilt), -std::sin(tilt));
  R_BC.col(1) = Eigen::Vector3d(-1, 0, 0);
  R_BC.col(2) = R_BC.col(0).cross(R_BC.col(1));
  return R_BC;
}

/// Exact pixel flow of a rolling-shutter camera (vision::RollingShutter's row
/// timing: row y exposed at (y / height - 1/2) readout_s after the frame's
/// time, the first frame's at t = 0, the second's at dt_s) on a body that
/// starts at the origin of the world W = B(0), moves at v_W and turns about
/// the fixed unit axis u_B by theta(t) = w0 t + acc t^2 / 2. The scene is the
/// left wall y_W = wall_distance_m, or points at infinity everywhere when it
/// is infinite. The second row is found by fixed-point iteration (its time
/// depends on it). Pixels without a ray or whose point leaves the image are
/// invalid.
inline PixelFlow RollingShutterFlow(const CameraRig& rig, double wall_distance_m, const Eigen::Vector3d& v_W,
                                    const Eigen::Vector3d& u_B, double w0_rad_per_s, double acc_rad_per_s2,
                                    double dt_s, double readout_s) {
  const CameraModel& cam = rig.model;
  const double H = cam.height();
  const auto shift = [&](double y) { return (y / H - 0.5) * readout_s; };
  // R_WB(t) = R_B(0)B(t) = exp([u] theta(t)) (RodriguesR_B1B0 gives its transpose).
  const auto R_BW = [&](double t) {
    return RodriguesR_B1B0(u_B, w0_rad_per_s * t + 0.5 * acc_rad_per_s2 * t * t);
  };
  const bool at_infinity = !std::isfinite(wall_distance_m);
  return FlowFromEndPixels(cam, [&](const Eigen::Vector2d& uv0,
                                    const Eigen::Vector3d& g_C) -> std::optional<Eigen::Vector2d> {
    const double a = shift(uv0.y());
    const Eigen::Vector3d g_W = R_BW(a).transpose() * (rig.R_BC * g_C);
    if (!at_infinity && !(g_W.y() > 1e-9)) return std::nullopt;
    const Eigen::Vector3d p_a = v_W * a;
    const Eigen::Vector3d X_W =
        at_infinity ? g_W : Eigen::Vector3d(p_a + (wall_distance_m - p_a.y()) / g_W.y() * g_W);
    Eigen::Vector2d uv1 = uv0;
    for (int it = 0; it < 12; ++it) {
      const double b = dt_s + shift(uv1.y());
      const Eigen::Vector3d d_W = at_infinity ? X_W : Eigen::Vector3d(X_W - v_W * b);
      const Eigen::Vector3d d_C = rig.R_BC.transpose() * (R_BW(b) * d_W);
      const auto next = cam.RayToPixel(d_C);
      if (!next) return std::nullopt;
      uv1 = *next;
    }
    return uv1;
  });
}

/// Camera rigs covering every camera model, each placed so that it sees part
/// of the left wall (fisheyes and the pinhole look left and a little down).
inline std::vector<CameraRig> AllRigs() {
  std::vector<std::string> specs = {
      "equirect:256x128",
      "cylinder:360x48:60",
      "fisheye:200x200:180:equidistant",
      "fisheye:200x200:200:equisolid",
      "fisheye:200x200:170:stereographic",
      "fisheye:200x200:180:orthographic",
      "pinhole:200x150:90",
      std::string("kb:") + WALLFLOW_SOURCE_DIR + "/data/cameras/kb_fisheye_640x480.yaml",
  };
  const Eigen::Matrix3d R_BC_left = LeftLookingR_BC();
  std::vector<CameraRig> rigs;
  for (const auto& s : specs) {
    CameraRig rig{CameraModel::Parse(s)};
    if (!rig.model.wraps_horizontally()) rig.R_BC = R_BC_left;
    rigs.push_back(rig);
  }
  return rigs;
}

}  // namespace wallflow::vision::testing
