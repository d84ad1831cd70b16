// Camera models against closed forms, OpenCV's own fisheye projection, round
// trips and finite differences.
#include "vision/camera_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>
#include <string>
#include <vector>

#include "control/frames.h"

namespace wallflow::vision {
namespace {

const std::string kKbFile = std::string(WALLFLOW_SOURCE_DIR) + "/data/cameras/kb_fisheye_640x480.yaml";

std::vector<std::string> AllSpecs() {
  return {"equirect:512x256",
          "equirect:37x19",
          "cylinder:360x48:40",
          "cylinder:200x100:150deg",
          "fisheye:400x300:180:equidistant",
          "fisheye:256x256:360:equidistant",
          "fisheye:300x300:200:equisolid",
          "fisheye:300x300:360:equisolid",
          "fisheye:300x200:150:stereographic",
          "fisheye:320x320:300:stereographic",
          "fisheye:300x300:120:orthographic",
          "fisheye:300x300:180:orthographic",
          "pinhole:640x480:90",
          "pinhole:101x77:30",
          "kb:" + kKbFile};
}

// Round trips only meet double rounding and, for Kannala-Brandt, a Newton
// solve converged to 1e-15 rad; 1e-9 px leaves a wide margin yet would catch
// any half-pixel convention slip.
constexpr double kRoundTripTol_px = 1e-9;
constexpr double kRoundTripTol_rad = 1e-9;

TEST(CameraModel, PixelRayPixelRoundTripAtRandomPixels) {
  std::mt19937 rng(7);
  for (const auto& spec : AllSpecs()) {
    const CameraModel cam = CameraModel::Parse(spec);
    std::uniform_real_distribution<double> du(0.0, cam.width()), dv(0.0, cam.height());
    int mapped = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector2d uv(du(rng), dv(rng));
      const auto ray = cam.PixelToRay(uv);
      if (!ray) continue;
      ++mapped;
      EXPECT_NEAR(ray->norm(), 1.0, 1e-12) << spec;
      const auto back = cam.RayToPixel(*ray);
      ASSERT_TRUE(back.has_value()) << spec << " uv=" << uv.transpose();
      EXPECT_NEAR(back->x(), uv.x(), kRoundTripTol_px) << spec << " uv=" << uv.transpose();
      EXPECT_NEAR(back->y(), uv.y(), kRoundTripTol_px) << spec << " uv=" << uv.transpose();
    }
    // Every model maps at least half its image (a fisheye's circle in a
    // rectangle covers pi/4 of a square; the 4:3 one ~59 %).
    EXPECT_GT(mapped, 1000) << spec;
  }
}

TEST(CameraModel, RayPixelRayRoundTripAtRandomRays) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  for (const auto& spec : AllSpecs()) {
    const CameraModel cam = CameraModel::Parse(spec);
    int mapped = 0;
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector3d ray = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const auto uv = cam.RayToPixel(ray * 3.7);  // Need not be unit.
      if (!uv) continue;
      ++mapped;
      EXPECT_GE(uv->x(), 0.0);
      EXPECT_LE(uv->x(), cam.width());
      EXPECT_GE(uv->y(), 0.0);
      EXPECT_LE(uv->y(), cam.height());
      const auto back = cam.PixelToRay(*uv);
      ASSERT_TRUE(back.has_value()) << spec;
      EXPECT_LT((*back - ray).norm(), kRoundTripTol_rad) << spec << " ray=" << ray.transpose();
    }
    // The narrowest (pinhole 30 x 23 degrees) sees ~1.7 % of the sphere: ~340 rays.
    EXPECT_GT(mapped, 150) << spec;
  }
}

TEST(CameraModel, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(13);
  std::normal_distribution<double> g(0.0, 1.0);
  // Central differences with h = 1e-6 on a unit ray: truncation ~h^2 |u'''| and
  // rounding ~eps |u| / h ~ 1e-7 px for u ~ 1e3 px; relative 1e-5 of the
  // Jacobian's size plus 1e-5 px/rad covers both.
  constexpr double kH = 1e-6;
  for (const auto& spec : AllSpecs()) {
    const CameraModel cam = CameraModel::Parse(spec);
    int checked = 0;
    for (int i = 0; i < 3000 && checked < 200; ++i) {
      const Eigen::Vector3d ray = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const auto uv = cam.RayToPixel(ray);
      if (!uv) continue;
      // Keep clear of the panorama seam, image borders and poles, where the
      // difference quotient straddles a discontinuity.
      if (uv->x() < 2 || uv->x() > cam.width() - 2 || uv->y() < 2 || uv->y() > cam.height() - 2) {
        continue;
      }
      if (std::hypot(ray.x(), ray.y()) < 0.05) continue;
      const Eigen::Matrix<double, 2, 3> J = cam.ProjectionJacobian(ray);
      Eigen::Matrix<double, 2, 3> Jfd;
      bool ok = true;
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d dp = ray, dm = ray;
        dp[k] += kH;
        dm[k] -= kH;
        const auto up = cam.RayToPixel(dp), um = cam.RayToPixel(dm);
        if (!up || !um) { ok = false; break; }
        Jfd.col(k) = (*up - *um) / (2 * kH);
      }
      if (!ok) continue;
      ++checked;
      const double tol = 1e-5 * J.norm() + 1e-5;
      EXPECT_LT((J - Jfd).norm(), tol) << spec << " ray=" << ray.transpose() << "\nJ=\n"
                                        << J << "\nfd=\n" << Jfd;
      // The radial direction does not move the pixel: rays need not be unit.
      EXPECT_LT((J * ray).norm(), tol) << spec;
    }
    EXPECT_GT(checked, 20) << spec;
  }
}

// DESIGN.md: equirect alpha = pi (1 - 2u/W), beta = pi (1/2 - v/H).
TEST(CameraModel, EquirectFollows360VideoLayout) {
  const CameraModel cam = CameraModel::Parse("equirect:400x200");
  EXPECT_TRUE(cam.wraps_horizontally());
  const auto centre = cam.PixelToRay({200.0, 100.0});
  EXPECT_LT((*centre - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  // A quarter of the width right of centre looks to the body's right (-y).
  EXPECT_LT((*cam.PixelToRay({300.0, 100.0}) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((*cam.PixelToRay({100.0, 100.0}) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  EXPECT_LT((*cam.PixelToRay({17.0, 0.0}) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  // Pixel centre (col + 0.5): column 0's centre sits half a column anticlockwise of
  // straight behind.
  const Eigen::Vector3d r0 = *cam.PixelToRay({0.5, 100.0});
  EXPECT_NEAR(std::atan2(r0.y(), r0.x()), kPi * (1.0 - 1.0 / 400.0), 1e-12);
  // Straight behind sits on the seam u = 0 (never W).
  EXPECT_NEAR(cam.RayToPixel(Eigen::Vector3d(-1, 0, 0))->x(), 0.0, 1e-9);
}

TEST(CameraModel, CylinderRowsLinearInTanElevation) {
  const CameraModel cam = CameraModel::Parse("cylinder:360x48:40deg");
  const double f = 24.0 / std::tan(20.0 * kPi / 180.0);
  const Eigen::Vector3d ray = RayFromAzimuthElevation(0.3, 0.2);
  const auto uv = cam.RayToPixel(ray);
  ASSERT_TRUE(uv.has_value());
  EXPECT_NEAR(uv->y(), 24.0 - f * std::tan(0.2), 1e-9);
  EXPECT_NEAR(uv->x(), 180.0 * (1.0 - 0.3 / kPi), 1e-9);
  // The top row is the upper edge of the vertical field of view.
  const Eigen::Vector3d top = *cam.PixelToRay({180.0, 0.0});
  EXPECT_NEAR(std::asin(top.z()), 20.0 * kPi / 180.0, 1e-12);
  EXPECT_FALSE(cam.RayToPixel(RayFromAzimuthElevation(0.0, 0.5)).has_value());
}

TEST(CameraModel, FisheyeRadialLawsAndOrientation) {
  struct Case { std::string model; double (*r)(double f, double t); };
  const std::vector<Case> cases = {
      {"equidistant", [](double f, double t) { return f * t; }},
      {"equisolid", [](double f, double t) { return 2 * f * std::sin(t / 2); }},
      {"stereographic", [](double f, double t) { return 2 * f * std::tan(t / 2); }},
      {"orthographic", [](double f, double t) { return f * std::sin(t); }},
  };
  for (const auto& c : cases) {
    const std::string spec = "fisheye:300x200:160:" + c.model;
    const CameraModel cam = CameraModel::Parse(spec);
    // Image circle radius min(W, H)/2 = 100 px at theta = 80 degrees.
    const double f = 100.0 / c.r(1.0, 80.0 * kPi / 180.0);
    const double theta = 0.6;
    // A ray tilted up from the axis lands straight above the centre.
    const auto up = cam.RayToPixel(Eigen::Vector3d(std::cos(theta), 0.0, std::sin(theta)));
    ASSERT_TRUE(up.has_value()) << spec;
    EXPECT_NEAR(up->x(), 150.0, 1e-9) << spec;
    EXPECT_NEAR(up->y(), 100.0 - c.r(f, theta), 1e-9) << spec;
    // A ray to the left (+y) lands left of centre.
    const auto left = cam.RayToPixel(Eigen::Vector3d(std::cos(theta), std::sin(theta), 0.0));
    EXPECT_NEAR(left->x(), 150.0 - c.r(f, theta), 1e-9) << spec;
    EXPECT_NEAR(left->y(), 100.0, 1e-9) << spec;
    // Outside the field of view (85 degrees off axis) nothing maps.
    EXPECT_FALSE(cam.RayToPixel(Eigen::Vector3d(std::cos(1.48), 0.0, std::sin(1.48))).has_value())
        << spec;
    // The corners lie outside the image circle.
    EXPECT_FALSE(cam.PixelToRay({1.0, 1.0}).has_value()) << spec;
  }
}

TEST(CameraModel, PinholeClosedForm) {
  const CameraModel cam = CameraModel::Parse("pinhole:640x480:90");
  const double f = 320.0;  // (W/2) / tan(45 deg)
  const Eigen::Vector3d ray(2.0, -0.3, 0.5);
  const auto uv = cam.RayToPixel(ray);
  ASSERT_TRUE(uv.has_value());
  EXPECT_NEAR(uv->x(), 320.0 + f * 0.3 / 2.0, 1e-9);
  EXPECT_NEAR(uv->y(), 240.0 - f * 0.5 / 2.0, 1e-9);
  EXPECT_FALSE(cam.RayToPixel(Eigen::Vector3d(-1.0, 0.0, 0.0)).has_value());
  EXPECT_FALSE(cam.RayToPixel(Eigen::Vector3d(1.0, 0.0, 0.9)).has_value());  // Above the top row.
}

// The independent reference for Kannala-Brandt: OpenCV's own fisheye projection
// in its (right, down, forward) frame.
TEST(CameraModel, KannalaBrandtMatchesOpenCvFisheyeProjectPoints) {
  const CameraModel cam = CameraModel::Parse("kb:" + kKbFile);
  EXPECT_EQ(cam.width(), 640);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_EQ(cam.projection(), Projection::kKannalaBrandt);
  const cv::Matx33d K(150.0, 0, 321.5, 0, 149.0, 238.25, 0, 0, 1);
  const cv::Vec4d D(-0.013, 0.0021, -0.0004, 0.00002);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<cv::Point3d> pts_cv;
  std::vector<Eigen::Vector3d> rays_C;
  while (pts_cv.size() < 300) {
    Eigen::Vector3d r(std::abs(g(rng)) + 0.2, g(rng), g(rng));  // In front (OpenCV needs z > 0).
    rays_C.push_back(r);
    pts_cv.emplace_back(-r.y(), -r.z(), r.x());
  }
  std::vector<cv::Point2d> px;
  cv::fisheye::projectPoints(pts_cv, px, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
  int inside = 0;
  for (std::size_t i = 0; i < rays_C.size(); ++i) {
    const auto uv = cam.RayToPixel(rays_C[i]);
    const bool in_image = px[i].x >= 0 && px[i].x <= 640 && px[i].y >= 0 && px[i].y <= 480;
    EXPECT_EQ(uv.has_value(), in_image) << i;
    if (!uv) continue;
    ++inside;
    // Same formula, different rounding order: 1e-9 px.
    EXPECT_NEAR(uv->x(), px[i].x, 1e-9);
    EXPECT_NEAR(uv->y(), px[i].y, 1e-9);
  }
  EXPECT_GT(inside, 100);
  // The sample calibration sees beyond 90 degrees off axis (a ray slightly behind).
  EXPECT_GT(cam.fov_rad(), kPi);
  EXPECT_TRUE(cam.RayToPixel(Eigen::Vector3d(-0.05, 0.0, 1.0)).has_value());
}

TEST(CameraModel, CameraRigDefaultsToIdentity) {
  const CameraRig rig{CameraModel::Parse("equirect:64x32")};
  EXPECT_TRUE(rig.R_BC.isIdentity());
}

void ExpectParseError(const std::string& spec, const std::string& fragment) {
  try {
    CameraModel::Parse(spec);
    ADD_FAILURE() << "no error for " << spec;
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'" + spec + "'"), std::string::npos) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

TEST(CameraModel, ParseErrorsNameSpecAndCulprit) {
  ExpectParseError("equirect:0x256", "0x256");
  ExpectParseError("equirect:512x16385", "16385");
  ExpectParseError("equirect:512", "'512'");
  ExpectParseError("equirect:-5x3", "-5x3");
  ExpectParseError("equirect:512x256:3", "equirect:WxH");
  ExpectParseError("cylinder:360x48", "cylinder:WxH:VFOV");
  ExpectParseError("cylinder:360x48:180", "'180'");
  ExpectParseError("cylinder:360x48:abc", "'abc'");
  ExpectParseError("fisheye:300x300:180:fancy", "'fancy'");
  ExpectParseError("fisheye:300x300:361:equidistant", "'361'");
  ExpectParseError("fisheye:300x300:190:orthographic", "'190'");
  ExpectParseError("fisheye:300x300:360:stereographic", "'360'");
  ExpectParseError("fisheye:300x300:0:equisolid", "'0'");
  ExpectParseError("pinhole:640x480:180", "'180'");
  ExpectParseError("pinhole:640x480:nan", "'nan'");
  ExpectParseError("spherical:10x10", "'spherical'");
  ExpectParseError("kb:/nonexistent/calib.yaml", "/nonexistent/calib.yaml");
  ExpectParseError("kb:", "kb:FILE");
  ExpectParseError("", "unknown camera model");
}

}  // namespace
}  // namespace wallflow::vision
