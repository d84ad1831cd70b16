// Derotation: the rotational flow of a gyro rate, exactly through each camera
// model, removes a synthesised pure rotation; it matches closed forms and the
// camera's own Jacobian to first order.
#include "vision/derotation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "synthetic_flow.h"
#include "vision/resampling.h"

namespace wallflow::vision {
namespace {

using testing::AllRigs;
using testing::LeftWallFlow;

const Eigen::Vector3d kW_WB_B(0.4, -0.3, 1.1);  // rad/s, a turn about every axis
constexpr double kDt_s = 0.05;

// A pure rotation, synthesised point by point (cv::Rodrigues, not the code under
// test), is removed to float precision: the pixel flow is stored as float, so
// residuals of ~1e-4 px on images a few hundred pixels wide are rounding.
constexpr double kResidualTol_px = 2e-3;

TEST(Derotator, RemovesAPureRotationOnEveryCameraModel) {
  for (const CameraRig& rig : AllRigs()) {
    const PixelFlow rotation =
        LeftWallFlow(rig, 1.0, Eigen::Vector3d::Zero(), kW_WB_B, kDt_s, /*sky_invalid=*/false);
    const Derotator derotator(rig);
    const PixelFlow left = derotator.Derotate(rotation, kW_WB_B, kDt_s);
    int checked = 0;
    double worst = 0.0;
    for (int r = 0; r < left.height(); ++r) {
      for (int c = 0; c < left.width(); ++c) {
        if (!left.valid.at<std::uint8_t>(r, c)) continue;
        const cv::Vec2f f = left.flow_px_per_frame.at<cv::Vec2f>(r, c);
        worst = std::max(worst, double(std::hypot(f[0], f[1])));
        ++checked;
      }
    }
    EXPECT_GT(checked, left.width() * left.height() / 4) << rig.model.spec();
    EXPECT_LT(worst, kResidualTol_px) << rig.model.spec();
  }
}

// Pure yaw on an equirect panorama: every pixel moves by w dt W / (2 pi)
// columns to the right (azimuth decreases, u = W/2 (1 - alpha/pi) grows), no rows.
TEST(Derotator, YawOnEquirectIsAUniformColumnShift) {
  const CameraRig rig{CameraModel::Parse("equirect:360x180")};
  const double w = 0.7;
  const cv::Mat rot = Derotator(rig).RotationalFlow(Eigen::Vector3d(0, 0, w), kDt_s);
  const double expected_du = w * kDt_s * 360.0 / (2.0 * std::acos(-1.0));
  constexpr double kTol_px = 1e-4;  // float storage of a ~2 px shift
  for (int r = 1; r < rot.rows - 1; ++r) {
    for (int c = 0; c < rot.cols; ++c) {
      const cv::Vec2f f = rot.at<cv::Vec2f>(r, c);
      ASSERT_NEAR(f[0], expected_du, kTol_px) << r << "," << c;
      ASSERT_NEAR(f[1], 0.0, kTol_px) << r << "," << c;
    }
  }
}

// To first order the rotational pixel flow is J(g) (-w x g) dt with J the
// camera's own projection Jacobian (an independently written, separately
// tested function). The exact flow differs by O((w dt)^2) times the image scale.
TEST(Derotator, MatchesTheJacobianToFirstOrder) {
  const double dt = 1e-3;
  for (const CameraRig& rig : AllRigs()) {
    const cv::Mat rot = Derotator(rig).RotationalFlow(kW_WB_B, dt);
    const Eigen::Vector3d w_C = rig.R_BC.transpose() * kW_WB_B;
    const double scale_px_per_rad = rig.model.width();  // generous: every model's focal length is below this
    const double tol_px = 10.0 * scale_px_per_rad * std::pow(kW_WB_B.norm() * dt, 2);
    int checked = 0;
    for (int r = 2; r < rot.rows - 2; r += 7) {
      for (int c = 2; c < rot.cols - 2; c += 7) {
        const auto g = rig.model.PixelToRay(Eigen::Vector2d(c + 0.5, r + 0.5));
        const cv::Vec2f f = rot.at<cv::Vec2f>(r, c);
        if (!g || std::isnan(f[0])) continue;
        if (std::hypot(g->x(), g->y()) < 0.1) continue;  // panorama poles: azimuth ill-conditioned
        const Eigen::Vector2d lin = rig.model.ProjectionJacobian(*g) * (-w_C.cross(*g)) * dt;
        EXPECT_NEAR(f[0], lin.x(), tol_px) << rig.model.spec() << " " << r << "," << c;
        EXPECT_NEAR(f[1], lin.y(), tol_px) << rig.model.spec() << " " << r << "," << c;
        ++checked;
      }
    }
    EXPECT_GT(checked, 50) << rig.model.spec();
  }
}

// The resamplers derotate in ray space: a pure rotation gives zero circle and
// sphere flow wherever the camera sees, on every model.
TEST(Derotator, ResamplersRemoveAPureRotation) {
  // Not rounding but bilinear interpolation: the resampler reads the pixel flow
  // between pixel centres, and the rotational flow is curved across a pixel
  // (h^2/8 f''), most on the orthographic fisheye 72 degrees off axis (measured
  // 1.4e-3 rad/s there, 0.1 % of |w|; below 1e-4 on the panoramas' horizon).
  constexpr double kTol_rad_per_s = 3e-3;
  for (const CameraRig& rig : AllRigs()) {
    const PixelFlow rotation =
        LeftWallFlow(rig, 1.0, Eigen::Vector3d::Zero(), kW_WB_B, kDt_s, /*sky_invalid=*/false);
    const control::CircleFlow circle =
        CircleResampler(rig, {}).Resample(rotation, kDt_s, kW_WB_B);
    // Where the projection is well conditioned (see the sphere check below).
    const Eigen::Vector3d axis_B = rig.R_BC.col(0);
    int valid = 0;
    for (std::size_t i = 0; i < circle.size(); ++i) {
      if (!circle.valid[i]) continue;
      const Eigen::Vector3d g = RayFromAzimuthElevation(circle.grid.alpha_rad(i), 0.0);
      if (!rig.model.wraps_horizontally() && g.dot(axis_B) < std::cos(1.25)) continue;
      ++valid;
      EXPECT_NEAR(circle.flow_rad_per_s[i], 0.0, kTol_rad_per_s) << rig.model.spec() << " i=" << i;
    }
    EXPECT_GT(valid, 0) << rig.model.spec();
    const control::SphereFlow sphere =
        SphereResampler(rig, {}).Resample(rotation, kDt_s, kW_WB_B);
    // Only where the projection is well conditioned: near an equirect's poles
    // and at an orthographic fisheye's rim (dr/dtheta -> 0) the pixel flow of a
    // rotation is strongly curved across one pixel, and bilinear interpolation
    // of it errs by up to a few percent of |w| (measured 7 % at 89 degrees off
    // axis); the resampler is exact only up to that interpolation.
    int sphere_valid = 0;
    for (std::size_t j = 0; j < sphere.grid.n_elevation(); ++j) {
      for (std::size_t i = 0; i < sphere.grid.n_azimuth(); ++i) {
        const std::size_t k = sphere.grid.index(i, j);
        if (!sphere.valid[k]) continue;
        const Eigen::Vector3d g = sphere.grid.ray_B(i, j);
        const bool well_conditioned = rig.model.wraps_horizontally()
                                          ? std::abs(sphere.grid.beta_rad(j)) < 1.1
                                          : g.dot(axis_B) > std::cos(1.25);
        if (!well_conditioned) continue;
        ++sphere_valid;
        EXPECT_LT(sphere.flow_B[k].norm(), kTol_rad_per_s) << rig.model.spec() << " " << i << "," << j;
      }
    }
    EXPECT_GT(sphere_valid, 0) << rig.model.spec();
  }
}

TEST(Derotator, RejectsAFlowOfTheWrongSize) {
  const Derotator d(CameraRig{CameraModel::Parse("equirect:64x32")});
  PixelFlow f{cv::Mat(16, 16, CV_32FC2, cv::Scalar(0, 0)), cv::Mat(16, 16, CV_8UC1, cv::Scalar(255))};
  EXPECT_THROW(d.Derotate(f, Eigen::Vector3d::Zero(), 0.1), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::vision
