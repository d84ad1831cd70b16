// Resampling pixel flow onto the circle and the sphere reproduces the analytic
// motion field (vision/motion_field.h, and the paper's mu sin^2 alpha for the
// single wall) through every camera model.
#include "vision/resampling.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "control/single_wall.h"
#include "synthetic_flow.h"
#include "vision/motion_field.h"

namespace wallflow::vision {
namespace {

using testing::AllRigs;
using testing::LeftWallFlow;
using testing::LeftWallRange;

constexpr double kWall_m = 2.0;
const Eigen::Vector3d kV_WB_B(1.0, 0.0, 0.0);  // mu = 0.5 / s
constexpr double kMu_per_s = 0.5;
// A short frame interval, so that the finite displacement over dt is close to
// the instantaneous rate: the second-order term of a point's motion on the
// sphere is at most ~2 mu^2, so the log-map rate differs from dg/dt by at most
// ~mu^2 dt = 2.5e-4 rad/s; bilinear reading of the smooth wall flow between
// pixel centres adds less than 1e-4 mu on these grids.
constexpr double kDt_s = 1e-3;
constexpr double kTol_rad_per_s = 1e-3;

// Horizon-only circle, every camera model, translation only: the azimuth rate
// is the paper's single-wall flow mu sin^2(alpha) on the wall side (theta = 0).
/// The valid bearings of `circle`, each checked against the single wall's flow
/// (kWall_m on the left at kMu_per_s) to within tol.
int ValidBearingsOnTheLeftWall(const control::CircleFlow& circle, double tol) {
  int valid = 0;
  for (std::size_t i = 0; i < circle.size(); ++i) {
    if (!circle.valid[i]) continue;
    ++valid;
    EXPECT_NEAR(circle.flow_rad_per_s[i], control::SingleWallFlow(circle.grid.alpha_rad(i), 0.0, kMu_per_s),
                tol)
        << "alpha=" << circle.grid.alpha_rad(i);
  }
  return valid;
}

TEST(CircleResampler, ReproducesTheSingleWallFlowOnEveryCameraModel) {
  for (const CameraRig& rig : AllRigs()) {
    const PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, Eigen::Vector3d::Zero(), kDt_s);
    const control::CircleFlow circle = CircleResampler(rig, {}).Resample(flow, kDt_s);
    int valid = 0;
    for (std::size_t i = 0; i < circle.size(); ++i) {
      const double a = circle.grid.alpha_rad(i);
      if (a > kPi) {
        EXPECT_FALSE(circle.valid[i]) << rig.model.spec() << " sky at alpha=" << a;
      }
      if (!circle.valid[i]) continue;
      ++valid;
      EXPECT_NEAR(circle.flow_rad_per_s[i], control::SingleWallFlow(a, 0.0, kMu_per_s),
                  kTol_rad_per_s)
          << rig.model.spec() << " alpha=" << a;
    }
    EXPECT_GE(valid, 8) << rig.model.spec();
  }
}

// Panoramas see the whole wall side: every bearing in (0, pi) must be valid
// except the ones whose bilinear support straddles the wall/sky boundary.
TEST(CircleResampler, PanoramasMeasureTheWholeWallSide) {
  for (const char* spec : {"equirect:512x256", "cylinder:360x48:60"}) {
    const CameraRig rig{CameraModel::Parse(spec)};
    const PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, Eigen::Vector3d::Zero(), kDt_s);
    const control::CircleFlow circle = CircleResampler(rig, {}).Resample(flow, kDt_s);
    for (std::size_t i = 1; i + 1 < circle.size() / 2; ++i) EXPECT_TRUE(circle.valid[i]) << spec << i;
  }
}

// The elevation band: d(alpha)/dt of a vertical wall does not depend on
// elevation, so averaging 7 rows over +-25 degrees gives the horizon's value.
// (The tangent flow dg/dt . e_alpha would shrink by cos(beta) up to 9 %.)
TEST(CircleResampler, BandAveragingIsExactForAVerticalWall) {
  const CameraRig rig{CameraModel::Parse("cylinder:360x64:70")};
  const PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, Eigen::Vector3d::Zero(), kDt_s);
  CircleResamplerParams p;
  p.band_half_height_rad = 25.0 * kPi / 180.0;
  p.band_rows = 7;
  p.azimuth_subsamples = 3;
  // Three azimuth subsamples per cell average mu sin^2 over the cell: the
  // cell-mean differs from the centre value by mu (step^2 / 12) |cos 2a| <= 4e-4.
  EXPECT_GE(ValidBearingsOnTheLeftWall(CircleResampler(rig, p).Resample(flow, kDt_s),
                                       kTol_rad_per_s + 4e-4),
            28);
}

// The same band over a scene whose azimuth rate does change with elevation
// (a tilted camera axis would, too): band rows that see the sky are invalid and
// drop out, so the bearing still carries the wall's value, not a diluted one.
TEST(CircleResampler, BandIgnoresInvalidRows) {
  const CameraRig rig{CameraModel::Parse("cylinder:360x64:70")};
  PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, Eigen::Vector3d::Zero(), kDt_s);
  flow.valid.rowRange(0, 20).setTo(0);  // the upper rows: say, sky above a low wall
  CircleResamplerParams p;
  p.band_half_height_rad = 25.0 * kPi / 180.0;
  p.band_rows = 7;
  EXPECT_GE(ValidBearingsOnTheLeftWall(CircleResampler(rig, p).Resample(flow, kDt_s), kTol_rad_per_s),
            28);
}

// Translation and rotation together (exact motion of the points, rotation by
// cv::Rodrigues): with the gyro rate given, the circle flow is the
// translational flow alone.
TEST(CircleResampler, DerotatesInRaySpaceUnderCombinedMotion) {
  const Eigen::Vector3d w(0.2, -0.1, 0.8);
  for (const char* spec : {"equirect:512x256", "cylinder:360x48:60"}) {
    const CameraRig rig{CameraModel::Parse(spec)};
    const PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, w, kDt_s);
    const control::CircleFlow circle = CircleResampler(rig, {}).Resample(flow, kDt_s, w);
    for (std::size_t i = 0; i < circle.size(); ++i) {
      if (!circle.valid[i]) continue;
      EXPECT_NEAR(circle.flow_rad_per_s[i],
                  control::SingleWallFlow(circle.grid.alpha_rad(i), 0.0, kMu_per_s), kTol_rad_per_s)
          << spec << " alpha=" << circle.grid.alpha_rad(i);
    }
  }
}

// Rolling shutter. A fisheye looking left, tilted down and rolled 30 degrees
// about its optical axis, so that the circle's samples lie on rows up to
// about 60 apart; a 16.7 ms readout over 200 rows and a 30 fps pair.
CameraRig RolledFisheye() {
  CameraRig rig{CameraModel::Parse("fisheye:200x200:180:equidistant"), testing::LeftLookingR_BC()};
  const double roll = 30.0 * kPi / 180.0;
  Eigen::Matrix3d R_x;
  R_x << 1, 0, 0, 0, std::cos(roll), -std::sin(roll), 0, std::sin(roll), std::cos(roll);
  rig.R_BC = rig.R_BC * R_x;
  return rig;
}
constexpr double kReadout_s = 0.0167, kPair_s = 1.0 / 30;

// Points at infinity under a rate that changes fast (0.5 rad/s + 10 rad/s^2 t,
// about a fixed tilted axis): derotating every sample with the rotation over
// its own span leaves nothing; one rate for the whole pair leaves the change
// of rate across the rows.
TEST(CircleResampler, RollingShutterDerotationRemovesARotationThatVariesAcrossRows) {
  const CameraRig rig = RolledFisheye();
  const Eigen::Vector3d u = Eigen::Vector3d(0.2, -0.3, 0.9).normalized();
  const double w0 = 0.5, acc = 10.0;
  const auto mean_rate = [&](double a, double b) -> Eigen::Vector3d { return u * (w0 + acc * 0.5 * (a + b)); };
  const PixelFlow flow = testing::RollingShutterFlow(rig, std::numeric_limits<double>::infinity(),
                                                     Eigen::Vector3d::Zero(), u, w0, acc, kPair_s, kReadout_s);
  const CircleResampler resampler(rig, {});
  const control::CircleFlow rolling = resampler.Resample(flow, kPair_s, RollingShutter{kReadout_s, mean_rate});
  const control::CircleFlow global = resampler.Resample(flow, kPair_s, mean_rate(0.0, kPair_s));
  int valid = 0;
  double worst_global = 0.0;
  for (std::size_t i = 0; i < rolling.size(); ++i) {
    ASSERT_EQ(rolling.valid[i], global.valid[i]);
    if (!rolling.valid[i]) continue;
    ++valid;
    EXPECT_NEAR(rolling.flow_rad_per_s[i], 0.0, 1e-3) << "alpha=" << rolling.grid.alpha_rad(i);
    worst_global = std::max(worst_global, std::abs(global.flow_rad_per_s[i]));
  }
  EXPECT_GE(valid, 20);
  EXPECT_GT(worst_global, 0.02);
}

// A translation past the left wall with no rotation: each sample's azimuth
// change over its own span, divided by that span, is the single wall's flow
// (to the finite displacement's second order, mu^2 dt ~ 8e-3 rad/s).
TEST(CircleResampler, RollingShutterKeepsTheTranslationalFlow) {
  const CameraRig rig = RolledFisheye();
  const PixelFlow flow = testing::RollingShutterFlow(rig, kWall_m, kV_WB_B, Eigen::Vector3d::UnitZ(), 0.0, 0.0,
                                                     kPair_s, kReadout_s);
  const auto no_rate = [](double, double) -> Eigen::Vector3d { return Eigen::Vector3d::Zero(); };
  const control::CircleFlow circle =
      CircleResampler(rig, {}).Resample(flow, kPair_s, RollingShutter{kReadout_s, no_rate});
  EXPECT_GE(ValidBearingsOnTheLeftWall(circle, 1e-2), 20);
}

// A flow that leaves the image, or is not finite, has no end row: its span
// stays within half a readout of the pair (where a log that covers the pair's
// rows has rates).
TEST(CircleResampler, RollingShutterSpansStayWithinTheFramesReadout) {
  const CameraRig rig = RolledFisheye();
  const PixelFlow out_of_view{cv::Mat(200, 200, CV_32FC2, cv::Scalar(0.0f, 500.0f)),
                              cv::Mat(200, 200, CV_8UC1, cv::Scalar(255))};
  const auto covered = [&](double a, double b) -> Eigen::Vector3d {
    if (!(a >= -0.5 * kReadout_s - 1e-12 && b <= kPair_s + 0.5 * kReadout_s + 1e-12)) {
      throw std::out_of_range("span outside the readout");
    }
    return Eigen::Vector3d::Zero();
  };
  const control::CircleFlow circle =
      CircleResampler(rig, {}).Resample(out_of_view, kPair_s, RollingShutter{kReadout_s, covered});
  for (auto v : circle.valid) EXPECT_FALSE(v);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const PixelFlow nowhere{cv::Mat(200, 200, CV_32FC2, cv::Scalar(nan, nan)),
                          cv::Mat(200, 200, CV_8UC1, cv::Scalar(255))};
  const control::CircleFlow none =
      CircleResampler(rig, {}).Resample(nowhere, kPair_s, RollingShutter{kReadout_s, covered});
  for (auto v : none.valid) EXPECT_FALSE(v);
}

// Readout 0 is the global shutter, bit for bit.
TEST(CircleResampler, ZeroReadoutIsTheGlobalShutter) {
  const CameraRig rig = RolledFisheye();
  const Eigen::Vector3d w(0.1, -0.2, 0.7);
  const PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, w, kPair_s);
  const CircleResampler resampler(rig, {});
  const auto constant = [&](double, double) { return w; };
  const control::CircleFlow a = resampler.Resample(flow, kPair_s, w);
  const control::CircleFlow b = resampler.Resample(flow, kPair_s, RollingShutter{0.0, constant});
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_EQ(a.flow_rad_per_s, b.flow_rad_per_s);
}

// Sphere: the tangent flow at each grid ray is TranslationalFlow(g, range, v).
TEST(SphereResampler, ReproducesTheAnalyticTangentFlow) {
  for (const char* spec : {"equirect:512x256", "fisheye:400x400:180:equidistant"}) {
    CameraRig rig{CameraModel::Parse(spec)};
    if (!rig.model.wraps_horizontally()) rig.R_BC = testing::LeftLookingR_BC();
    const PixelFlow flow = LeftWallFlow(rig, kWall_m, kV_WB_B, Eigen::Vector3d::Zero(), kDt_s);
    const control::SphereFlow sphere = SphereResampler(rig, {32, 16, 0.75}).Resample(flow, kDt_s);
    int valid = 0;
    for (std::size_t j = 0; j < sphere.grid.n_elevation(); ++j) {
      for (std::size_t i = 0; i < sphere.grid.n_azimuth(); ++i) {
        const std::size_t k = sphere.grid.index(i, j);
        const Eigen::Vector3d g = sphere.grid.ray_B(i, j);
        if (!sphere.valid[k]) continue;
        // Equirect rows near the poles: the wall's flow is curved across one
        // pixel there (see derotation_test); keep to |beta| < 63 degrees.
        if (std::abs(sphere.grid.beta_rad(j)) > 1.1) continue;
        ++valid;
        const Eigen::Vector3d expected = TranslationalFlow(g, LeftWallRange(g, kWall_m), kV_WB_B);
        EXPECT_LT((sphere.flow_B[k] - expected).norm(), kTol_rad_per_s) << spec << " " << i << "," << j;
        EXPECT_NEAR(sphere.flow_B[k].dot(g), 0.0, 1e-12) << "tangent to the sphere";
      }
    }
    EXPECT_GE(valid, 40) << spec;
  }
}

// Validity-aware: a sample whose taps are all invalid is invalid; with one of
// four equal taps invalid (support 0.75) it is valid and uses the other three.
TEST(CircleResampler, SampleNeedsEnoughValidSupport) {
  const CameraRig rig{CameraModel::Parse("cylinder:360x48:60")};
  PixelFlow flow{cv::Mat(48, 360, CV_32FC2, cv::Scalar(1.0f, 0.0f)),
                 cv::Mat(48, 360, CV_8UC1, cv::Scalar(0))};
  const control::CircleFlow none = CircleResampler(rig, {}).Resample(flow, 0.1);
  for (auto v : none.valid) EXPECT_FALSE(v);
  flow.valid.setTo(255);
  const control::CircleFlow all = CircleResampler(rig, {}).Resample(flow, 0.1);
  // One column to the right is -2 pi / 360 rad of azimuth; over 0.1 s.
  const double expected = -(2.0 * kPi / 360.0) / 0.1;
  for (std::size_t i = 0; i < all.size(); ++i) {
    ASSERT_TRUE(all.valid[i]);
    EXPECT_NEAR(all.flow_rad_per_s[i], expected, 1e-9);
  }
}

TEST(CircleResampler, RejectsBadParamsAndInputs) {
  const CameraRig rig{CameraModel::Parse("equirect:64x32")};
  CircleResamplerParams p;
  p.bearings = 30;
  EXPECT_THROW(CircleResampler(rig, p), std::invalid_argument);
  p = {};
  p.min_support = 0.0;
  EXPECT_THROW(CircleResampler(rig, p), std::invalid_argument);
  const CircleResampler r(rig, {});
  PixelFlow f{cv::Mat(32, 64, CV_32FC2, cv::Scalar(0, 0)), cv::Mat(32, 64, CV_8UC1, cv::Scalar(255))};
  EXPECT_THAT([&] { r.Resample(f, 0.0); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("dt")));
  PixelFlow g{cv::Mat(16, 64, CV_32FC2, cv::Scalar(0, 0)), cv::Mat(16, 64, CV_8UC1, cv::Scalar(255))};
  EXPECT_THAT([&] { r.Resample(g, 0.1); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("64x16")));
  const auto zero = [](double, double) -> Eigen::Vector3d { return Eigen::Vector3d::Zero(); };
  for (const double readout : {-0.01, 0.1, std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_THAT([&] { r.Resample(f, 0.1, RollingShutter{readout, zero}); },
                ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("readout")))
        << readout;
  }
  EXPECT_THAT([&] { r.Resample(f, 0.1, RollingShutter{0.01, {}}); },
              ::testing::ThrowsMessage<std::invalid_argument>(::testing::HasSubstr("rate_B")));
}

}  // namespace
}  // namespace wallflow::vision
