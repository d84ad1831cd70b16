// The stabiliser's orientation streams (apps/io/telemetry.h: CORI, IORI, GRAV)
// composed into the image's rotation and gravity, and the level body frame
// (apps/run/video_run.h LevelFrame):
// - closed forms: telemetry built by hand from a known camera motion and a known
//   image motion, written in the convention telemetry.h states; the composition
//   must give back the image's rate and gravity exactly;
// - the real MAX clip, against references independent of the flow: CORI's
//   rotation between frames against the clip's own gyro mapped by its ORIN, and
//   the image's gravity against the stabiliser's horizon levelling (EISA
//   "HS HLevel": the image has no roll).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "apps/io/telemetry.h"
#include "apps/run/video_run.h"

namespace wallflow::io {
namespace {

const std::string kData = std::string(WALLFLOW_SOURCE_DIR) + "/data/gopro/";

Eigen::Quaterniond Exp(const Eigen::Vector3d& v) {
  const double a = v.norm();
  return a == 0 ? Eigen::Quaterniond::Identity() : Eigen::Quaterniond(Eigen::AngleAxisd(a, v / a));
}

/// A vector in C axes (x forward, y left, z up) in F axes (x right, y down, z forward).
Eigen::Vector3d CToF(const Eigen::Vector3d& c) { return {-c.y(), -c.z(), c.x()}; }

/// A rotation written in C axes, written in F axes (the same rotation).
Eigen::Quaterniond CToF(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d v = CToF(Eigen::Vector3d(q.vec()));
  return Eigen::Quaterniond(q.w(), v.x(), v.y(), v.z());
}

TelemetryStream Stream(const std::string& key, const std::vector<double>& t, const std::vector<Eigen::VectorXd>& v) {
  TelemetryStream s;
  s.key = key;
  s.elements = static_cast<std::size_t>(v.front().size());
  s.t_s = t;
  for (const auto& x : v) {
    for (Eigen::Index i = 0; i < x.size(); ++i) s.values.push_back(x[i]);
  }
  return s;
}

Eigen::VectorXd Wxyz(const Eigen::Quaterniond& q) {
  Eigen::VectorXd v(4);
  v << q.w(), q.x(), q.y(), q.z();
  return v;
}

/// A camera turning at w_cam (its body rate, C axes) whose stabiliser presents an image
/// turning at w_img about the world's vertical, pitched down by pitch_rad, without roll.
struct Stabilised {
  Eigen::Quaterniond A = Exp(Eigen::Vector3d(0.2, -0.4, 0.9));  // R_WC(0).
  Eigen::Vector3d w_cam{0.35, -0.6, 0.25};
  double pitch_rad = 0.13;
  Eigen::Vector3d down_V() const { return Eigen::Vector3d(std::sin(pitch_rad), 0, -std::cos(pitch_rad)); }
  Eigen::Vector3d w_img() const { return -0.3 * down_V(); }  // Yaw of 0.3 rad/s about the vertical.
  Eigen::Quaterniond B = Exp(Eigen::Vector3d(-0.1, 0.3, 0.5));  // R_WV(0).
  Eigen::Quaterniond R_WC(double t) const { return A * Exp(w_cam * t); }
  Eigen::Quaterniond R_WV(double t) const { return B * Exp(w_img() * t); }
  Eigen::Vector3d down_W() const { return B * down_V(); }

  Telemetry Build() const {
    std::vector<double> t;
    std::vector<Eigen::VectorXd> cori, iori, grav;
    for (int k = 0; k <= 45; ++k) {
      const double tk = k * 1001.0 / 30000.0;
      t.push_back(tk);
      // telemetry.h: CORI = R_FW, IORI = R_VF, both with F-axis components; GRAV = down in F.
      const Eigen::Quaterniond cori_k = CToF(R_WC(tk).conjugate());
      const Eigen::Quaterniond iori_k = CToF(R_WV(tk).conjugate() * R_WC(tk));
      cori.push_back(Wxyz(k % 3 ? cori_k : Eigen::Quaterniond(-cori_k.coeffs())));  // Either sign.
      iori.push_back(Wxyz(iori_k));
      grav.push_back(CToF(Eigen::Vector3d(R_WC(tk).conjugate() * down_W())));
    }
    Telemetry tel;
    tel.source = "synthetic.mp4";
    tel.streams = {Stream("CORI", t, cori), Stream("IORI", t, iori), Stream("GRAV", t, grav)};
    return tel;
  }
};

TEST(StabilisedTelemetry, ImageRateIsTheVirtualCamerasInC) {
  const Stabilised s;
  const Telemetry t = s.Build();
  const auto image = ImageOrientationOf(t);
  const auto camera = CameraOrientationOf(t);
  ASSERT_TRUE(image && camera);
  EXPECT_EQ(image->size(), 46u);
  EXPECT_EQ(image->source(), "synthetic.mp4 (CORI, IORI)");
  // Any interval, on or off the samples: the image turns at w_img, the body at w_cam.
  for (const auto& [a, b] : std::vector<std::pair<double, double>>{{0.0, 1001.0 / 30000}, {0.21, 0.26}, {0.1, 1.4}}) {
    EXPECT_LT((image->MeanRate(a, b) - s.w_img()).norm(), 1e-9) << a << " .. " << b;
    EXPECT_LT((camera->MeanRate(a, b) - s.w_cam).norm(), 1e-9) << a << " .. " << b;
  }
}

TEST(StabilisedTelemetry, ImageGravityAndTheLevelFrame) {
  const Stabilised s;
  const auto g = ImageGravityOf(s.Build());
  ASSERT_TRUE(g);
  EXPECT_EQ(g->samples, 46u);
  EXPECT_EQ(g->source, "synthetic.mp4 (GRAV, IORI)");
  EXPECT_LT((g->down_C - s.down_V()).norm(), 1e-9);
  EXPECT_LT(g->spread_rad, 1e-7);
  // The level frame: gravity along -z_B, the optical axis in the x_B-z_B plane, pitched down.
  const Eigen::Matrix3d R_BC = loop::LevelFrame(g->down_C);
  EXPECT_LT((R_BC * R_BC.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R_BC.determinant(), 1.0, 1e-12);
  EXPECT_LT((R_BC * g->down_C - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  const Eigen::Vector3d x = R_BC * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(x.y(), 0.0, 1e-12);
  EXPECT_NEAR(std::asin(-x.z()), s.pitch_rad, 1e-12);
  // A rolled, then pitched camera (R_BC = pitch * roll, no yaw): LevelFrame undoes exactly that.
  const Eigen::Matrix3d tilt = (Exp(Eigen::Vector3d(0, 0.15, 0)) * Exp(Eigen::Vector3d(0.2, 0, 0))).toRotationMatrix();
  const Eigen::Vector3d down_C = tilt.transpose() * Eigen::Vector3d(0, 0, -1);
  EXPECT_LT((loop::LevelFrame(down_C) - tilt).norm(), 1e-12);
  EXPECT_THROW(loop::LevelFrame(Eigen::Vector3d(-1, 0, 0)), std::invalid_argument);
  EXPECT_THROW(loop::LevelFrame(Eigen::Vector3d::Zero()), std::invalid_argument);
}

TEST(StabilisedTelemetry, MismatchedOrMissingStreams) {
  Telemetry t = Stabilised().Build();
  Telemetry only_cori = t;
  only_cori.streams.resize(1);
  EXPECT_FALSE(ImageOrientationOf(only_cori));
  EXPECT_TRUE(CameraOrientationOf(only_cori));
  EXPECT_FALSE(ImageGravityOf(only_cori));
  t.streams[1].t_s.back() += 0.01;
  EXPECT_THROW(ImageOrientationOf(t), std::runtime_error);
  t.streams[1].elements = 3;
  EXPECT_THROW(ImageOrientationOf(t), std::runtime_error);
}

// The real clip. The gyro is the clip's own GYRO in ORIN's axes (telemetry_test checks
// both against the gpmf-parser references): CORI's rotation from frame to frame must be
// the gyro's at the offset between the two that fits best (the camera's fusion lags its
// raw gyro), and the opposite sign (the other quaternion convention) must fit worse than
// no rotation at all.
TEST(StabilisedTelemetry, MaxClipCameraOrientationIsTheGyros) {
  const Telemetry t = ReadTelemetry(kData + "max-heromode.mp4");
  const auto camera = CameraOrientationOf(t);
  ASSERT_TRUE(camera);
  const vision::GyroLog gyro = GyroLogOf(t).Mapped(vision::GyroAxisMap::Parse(*CameraAxesOf(*t.Find("GYRO"))));
  double best = -1e9, best_offset = 0, reversed = 0;
  for (int i = -20; i <= 20; ++i) {
    const double off = 0.005 * i;
    double res = 0, res_rev = 0, tot = 0;
    for (std::size_t k = 5; k + 5 < camera->size(); ++k) {
      const double a = camera->t_s()[k], b = camera->t_s()[k + 1];
      const Eigen::Vector3d w = camera->MeanRate(a, b), g = gyro.MeanRate(a + off, b + off);
      res += (w - g).squaredNorm();
      res_rev += (w + g).squaredNorm();
      tot += g.squaredNorm();
    }
    if (1 - res / tot > best) {
      best = 1 - res / tot;
      best_offset = off;
      reversed = 1 - res_rev / tot;
    }
  }
  std::printf("CORI vs gyro: explained %.3f at gyro offset %.3f s; reversed sign %.3f\n", best, best_offset,
              reversed);
  EXPECT_GT(best, 0.95);  // Measured 0.999 at 0.015 s: CORI is the gyro integrated.
  EXPECT_LT(std::abs(best_offset), 0.05);
  EXPECT_LT(reversed, 0.0);
}

TEST(StabilisedTelemetry, MaxClipImageHasNoRollUnderHorizonLevelling) {
  const Telemetry t = ReadTelemetry(kData + "max-heromode.mp4");
  EXPECT_EQ(t.stabiliser, "HS HLevel");
  const auto g = ImageGravityOf(t);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->samples, 316u);
  // Each frame's roll (the image's left edge raised) is within a degree of zero (measured
  // 0.33 degrees at most): GRAV alone (the camera's own roll) reaches 12 degrees on this
  // walk, GRAV turned by IORI inverted 25.
  double worst = 0;
  for (const Eigen::Vector3d& d : g->frames_down_C) worst = std::max(worst, std::abs(std::atan2(d.y(), -d.z())));
  EXPECT_LT(worst * 180 / M_PI, 1.0);
  // The walker held the camera pitched down: 7.7 degrees measured.
  const double pitch_deg = std::asin(g->down_C.x()) * 180 / M_PI;
  EXPECT_GT(pitch_deg, 3.0);
  EXPECT_LT(pitch_deg, 15.0);
}

}  // namespace
}  // namespace wallflow::io
