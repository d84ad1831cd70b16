// True optic flow against independent references: the analytic motion field
// (central differences in time), exact ray-plane points projected through the
// camera model, and hand-built occlusion and field-of-view cases.
#include "render/true_flow.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "control/frames.h"
#include "render/renderer.h"

namespace wallflow::render {
namespace {

const std::string kKbSpec =
    std::string("kb:") + WALLFLOW_SOURCE_DIR + "/data/cameras/kb_fisheye_640x480.yaml";

Mesh Quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
          const Eigen::Vector3f& d, int material) {
  Mesh m;
  m.name = "quad";
  m.positions_W = {a, b, c, d};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.material = material;
  return m;
}

std::vector<Mesh> Room() {
  const Eigen::Vector3f lo(-4, -3, 0), hi(5, 3, 3);
  auto P = [&](int x, int y, int z) {
    return Eigen::Vector3f(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z());
  };
  return {Quad(P(0, 0, 0), P(1, 0, 0), P(1, 1, 0), P(0, 1, 0), 0),
          Quad(P(0, 0, 1), P(1, 0, 1), P(1, 1, 1), P(0, 1, 1), 0),
          Quad(P(0, 0, 0), P(1, 0, 0), P(1, 0, 1), P(0, 0, 1), 0),
          Quad(P(0, 1, 0), P(1, 1, 0), P(1, 1, 1), P(0, 1, 1), 0),
          Quad(P(0, 0, 0), P(0, 1, 0), P(0, 1, 1), P(0, 0, 1), 0),
          Quad(P(1, 0, 0), P(1, 1, 0), P(1, 1, 1), P(1, 0, 1), 0)};
}

std::vector<Material> Flat() {
  Material m;
  m.name = "flat";
  return {m};
}

/// X_WB moved for dt by body velocity v_WB_B and rate w_WB_B (first order).
Eigen::Isometry3d Move(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& v_WB_B,
                       const Eigen::Vector3d& w_WB_B, double dt) {
  Eigen::Isometry3d X = X_WB;
  X.translation() += X_WB.linear() * v_WB_B * dt;
  const Eigen::Vector3d phi = w_WB_B * dt;
  if (phi.norm() > 0) X.linear() = X_WB.linear() * Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
  return X;
}

// d(uv)/dt from the projection of a static point, by central differences in
// time, against the analytic field J R_CB (TranslationalFlow + RotationalFlow).
// The truncation error of a central difference is dt^2/6 u''' ~ 1e-6 u for
// dt = 1e-3 s; float depth and ray rounding cancel between the +dt and -dt flows
// to ~1e-5 px, i.e. 1e-2 px/s. Tolerance 2e-3 relative + 0.05 px/s.
TEST(TrueFlow, MatchesAnalyticMotionFieldForEveryCamera) {
  const Scene scene(Room(), Flat());
  const Eigen::Vector3d v(1.2, 0.4, -0.2), w(0.15, -0.1, 0.6);
  const Eigen::Isometry3d X = BodyPose({0.5, -0.4, 1.3}, 0.3, 0.05, -0.1);
  constexpr double kDt = 1e-3;
  for (const std::string spec : {"equirect:96x48", "cylinder:96x32:70", "fisheye:64x64:220:equidistant",
                                 "fisheye:64x48:180:equisolid", "fisheye:64x64:150:stereographic",
                                 "fisheye:64x64:160:orthographic", "pinhole:64x48:90", kKbSpec.c_str()}) {
    vision::CameraRig rig{vision::CameraModel::Parse(spec)};
    rig.R_BC = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1, 0.3).normalized()).toRotationMatrix();
    const Renderer renderer(scene, rig);
    const cv::Mat depth = renderer.RenderDepth(X);
    const vision::PixelFlow plus = ComputeTrueFlow(renderer.rays(), depth, X, Move(X, v, w, kDt), scene);
    const vision::PixelFlow minus = ComputeTrueFlow(renderer.rays(), depth, X, Move(X, v, w, -kDt), scene);
    const vision::PixelFlow rate = AnalyticPixelFlowRate(renderer.rays(), depth, v, w);
    int checked = 0;
    for (int r = 0; r < depth.rows; ++r) {
      for (int c = 0; c < depth.cols; ++c) {
        if (!plus.valid.at<std::uint8_t>(r, c) || !minus.valid.at<std::uint8_t>(r, c) ||
            !rate.valid.at<std::uint8_t>(r, c)) {
          continue;
        }
        const cv::Vec2f fp = plus.flow_px_per_frame.at<cv::Vec2f>(r, c);
        const cv::Vec2f fm = minus.flow_px_per_frame.at<cv::Vec2f>(r, c);
        const cv::Vec2f a = rate.flow_px_per_frame.at<cv::Vec2f>(r, c);
        const Eigen::Vector2d fd((fp[0] - fm[0]) / (2 * kDt), (fp[1] - fm[1]) / (2 * kDt));
        const Eigen::Vector2d an(a[0], a[1]);
        // Skip the sub-pixel neighbourhood of the panorama poles, where the
        // Jacobian blows up.
        if (an.norm() > 1e4) continue;
        ++checked;
        EXPECT_LT((fd - an).norm(), 2e-3 * an.norm() + 0.05)
            << spec << " pixel " << c << "," << r << " fd " << fd.transpose() << " analytic " << an.transpose();
      }
    }
    EXPECT_GT(checked, 800) << spec;
  }
}

// A large motion over a single plane: the expected flow from the exact
// ray-plane point (double precision, no renderer) projected into camera 2.
TEST(TrueFlow, MatchesExactPlanePointsProjectedIntoCameraTwo) {
  const float half = 100.0f;
  const Scene scene({Quad({-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}, 0)}, Flat());
  for (const std::string spec : {"equirect:128x64", "fisheye:96x96:190:equidistant", "pinhole:80x60:100"}) {
    vision::CameraRig rig{vision::CameraModel::Parse(spec)};
    if (!rig.model.wraps_horizontally()) {
      rig.R_BC = Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitY()).toRotationMatrix();  // Look down.
    }
    const Renderer renderer(scene, rig);
    const Eigen::Isometry3d X1 = BodyPose({0, 0, 2.0}, 0.2), X2 = BodyPose({0.3, -0.2, 2.1}, 0.35, 0.05, 0.02);
    const cv::Mat depth = renderer.RenderDepth(X1);
    const vision::PixelFlow flow = ComputeTrueFlow(renderer.rays(), depth, X1, X2, renderer.RenderDepth(X2));
    const Eigen::Matrix3d R_WC1 = X1.linear() * rig.R_BC, R_WC2 = X2.linear() * rig.R_BC;
    int checked = 0;
    for (int r = 0; r < depth.rows; ++r) {
      for (int c = 0; c < depth.cols; ++c) {
        const auto ray = rig.model.PixelToRay({c + 0.5, r + 0.5});
        if (!ray) continue;
        const Eigen::Vector3d d = R_WC1 * *ray;
        if (d.z() > -0.1) continue;  // Misses and grazing rays (far, float range error grows).
        const Eigen::Vector3d p_W = X1.translation() + (-X1.translation().z() / d.z()) * d;
        if (std::abs(p_W.x()) > 90 || std::abs(p_W.y()) > 90) continue;
        const auto uv2 = rig.model.RayToPixel(R_WC2.transpose() * (p_W - X2.translation()));
        const bool valid = flow.valid.at<std::uint8_t>(r, c) != 0;
        if (!uv2) {
          EXPECT_FALSE(valid) << spec << " pixel " << c << "," << r << " leaves the image";
          continue;
        }
        // Within rounding of the image border float and double may disagree.
        const double border = std::min({uv2->x(), uv2->y(), rig.model.width() - uv2->x(),
                                        rig.model.height() - uv2->y()});
        if (!valid && !rig.model.wraps_horizontally() && border < 1e-3) continue;
        ASSERT_TRUE(valid) << spec << " pixel " << c << "," << r << " uv2 " << uv2->transpose();
        double du = uv2->x() - (c + 0.5);
        if (rig.model.wraps_horizontally()) du -= depth.cols * std::floor(du / depth.cols + 0.5);
        const cv::Vec2f f = flow.flow_px_per_frame.at<cv::Vec2f>(r, c);
        ++checked;
        // Float range (1e-6 relative) and float rays (6e-8 rad) against double:
        // ~1e-3 px at these focal lengths even where the floor is 10 m away.
        EXPECT_NEAR(f[0], du, 2e-3) << spec << " pixel " << c << "," << r;
        EXPECT_NEAR(f[1], uv2->y() - (r + 0.5), 2e-3) << spec << " pixel " << c << "," << r;
      }
    }
    EXPECT_GT(checked, 500) << spec;
  }
}

// A wall at x = 5 behind a pillar at x = 2, |y| < 0.3. Camera 1 at y = 0 sees
// the wall at y = -1 (its line crosses x = 2 at y = -0.4); from camera 2 at
// y = 0.5 the line to it crosses x = 2 at y = -0.1, inside the pillar: occluded.
// The wall at y = 3 stays visible.
TEST(TrueFlow, OcclusionInFrameTwoIsInvalidByBothTests) {
  std::vector<Mesh> meshes = {Quad({5, 5, 0}, {5, -5, 0}, {5, -5, 3}, {5, 5, 3}, 0),
                              Quad({2, 0.3f, 0}, {2, -0.3f, 0}, {2, -0.3f, 3}, {2, 0.3f, 3}, 0)};
  const Scene scene(meshes, Flat());
  const vision::CameraRig rig{vision::CameraModel::Parse("equirect:512x256")};
  const Renderer renderer(scene, rig);
  const Eigen::Isometry3d X1 = BodyPose({0, 0, 1.5}, 0.0), X2 = BodyPose({0, 0.5, 1.5}, 0.0);
  const cv::Mat d1 = renderer.RenderDepth(X1), d2 = renderer.RenderDepth(X2);
  const vision::PixelFlow by_depth = ComputeTrueFlow(renderer.rays(), d1, X1, X2, d2);
  const vision::PixelFlow by_ray = ComputeTrueFlow(renderer.rays(), d1, X1, X2, scene);
  auto pixel_towards = [&](double y) {
    const auto uv = rig.model.RayToPixel(Eigen::Vector3d(5.0, y, 0.0));
    return cv::Point(int(uv->x()), int(uv->y()));
  };
  for (const auto* f : {&by_depth, &by_ray}) {
    EXPECT_EQ(f->valid.at<std::uint8_t>(pixel_towards(-1.0)), 0) << "occluded by the pillar";
    EXPECT_EQ(f->valid.at<std::uint8_t>(pixel_towards(3.0)), 255) << "visible";
    EXPECT_EQ(f->valid.at<std::uint8_t>(pixel_towards(0.0)), 255) << "the pillar itself";
  }
  // Sky pixels are invalid.
  EXPECT_EQ(by_ray.valid.at<std::uint8_t>(2, 256), 0);
  // The two occlusion tests agree except within a pixel of silhouettes.
  cv::Mat differ;
  cv::compare(by_depth.valid, by_ray.valid, differ, cv::CMP_NE);
  EXPECT_LT(cv::countNonZero(differ), 0.005 * differ.total());
}

// The panoramic occlusion pass has an AVX2 form (8 columns at a time, the
// tail by the portable loop): the same operations, so the same bits, here with
// occluded, visible, sky and seam-crossing pixels, at widths that are and are
// not multiples of 8. On a CPU without AVX2 both take the portable path.
TEST(TrueFlow, SimdOcclusionPassMatchesPortable) {
  std::vector<Mesh> meshes = {Quad({5, 5, 0}, {5, -5, 0}, {5, -5, 3}, {5, 5, 3}, 0),
                              Quad({2, 0.3f, 0}, {2, -0.3f, 0}, {2, -0.3f, 3}, {2, 0.3f, 3}, 0),
                              Quad({-3, -5, 0}, {-3, 5, 0}, {-3, 5, 3}, {-3, -5, 3}, 0)};
  const Scene scene(meshes, Flat());
  for (const std::string spec : {"equirect:512x256", "equirect:250x125", "cylinder:100x40:60"}) {
    const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse(spec)});
    const Eigen::Isometry3d X1 = BodyPose({0, 0, 1.5}, 0.1), X2 = BodyPose({0.05, 0.5, 1.55}, 0.2);
    const cv::Mat d1 = renderer.RenderDepth(X1), d2 = renderer.RenderDepth(X2);
    TrueFlowOptions portable;
    portable.simd = false;
    const vision::PixelFlow a = ComputeTrueFlow(renderer.rays(), d1, X1, X2, d2);
    const vision::PixelFlow b = ComputeTrueFlow(renderer.rays(), d1, X1, X2, d2, portable);
    EXPECT_EQ(std::memcmp(a.flow_px_per_frame.data, b.flow_px_per_frame.data, a.flow_px_per_frame.total() * 8), 0)
        << spec;
    EXPECT_EQ(cv::norm(a.valid, b.valid, cv::NORM_INF), 0.0) << spec;
    // Both kinds of invalid pixel occur: sky and hits occluded in frame 2.
    cv::Mat hit_invalid;
    cv::bitwise_and(d1 < std::numeric_limits<float>::infinity(), a.valid == 0, hit_invalid);
    EXPECT_GT(cv::countNonZero(hit_invalid), 0) << spec;
    EXPECT_GT(cv::countNonZero(a.valid), 0) << spec;
  }
}

TEST(TrueFlow, PanoramaYawGivesUniformWrappedFlow) {
  const Scene scene(Room(), Flat());
  const vision::CameraRig rig{vision::CameraModel::Parse("equirect:128x64")};
  const Renderer renderer(scene, rig);
  // Yawing left by 1.5 columns moves the whole scene 1.5 columns right.
  const Eigen::Isometry3d X1 = BodyPose({0.5, 0.2, 1.4}, 1.0), X2 = BodyPose({0.5, 0.2, 1.4}, 1.0 + 1.5 * kTwoPi / 128);
  const vision::PixelFlow f = ComputeTrueFlow(renderer.rays(), renderer.RenderDepth(X1), X1, X2, scene);
  EXPECT_EQ(cv::countNonZero(f.valid), 128 * 64) << "a closed room: every pixel valid";
  for (int r = 0; r < 64; ++r) {
    for (int c : {0, 1, 63, 126, 127}) {  // Including the seam.
      const cv::Vec2f v = f.flow_px_per_frame.at<cv::Vec2f>(r, c);
      EXPECT_NEAR(v[0], 1.5, 1e-3) << r << "," << c;
      EXPECT_NEAR(v[1], 0.0, 1e-3) << r << "," << c;
    }
  }
}

TEST(TrueFlow, PointsLeavingTheImageAreInvalid) {
  const Scene scene(Room(), Flat());
  const vision::CameraRig rig{vision::CameraModel::Parse("pinhole:60x40:60")};
  const Renderer renderer(scene, rig);
  // Yaw left 20 degrees: what was within 20 degrees of the right edge leaves.
  const Eigen::Isometry3d X1 = BodyPose({0, 0, 1.5}, 0.0), X2 = BodyPose({0, 0, 1.5}, 20.0 * kPi / 180.0);
  const vision::PixelFlow f = ComputeTrueFlow(renderer.rays(), renderer.RenderDepth(X1), X1, X2, scene);
  for (int r = 5; r < 35; ++r) {
    EXPECT_EQ(f.valid.at<std::uint8_t>(r, 59), 0) << r;
    EXPECT_EQ(f.valid.at<std::uint8_t>(r, 0), 255) << r;
  }
}

TEST(TrueFlow, AnalyticAngularFlowUsesTheSharedMotionField) {
  // Pure yaw rate w: every ray's dg/dt = -w z x g (RotationalFlow), whatever the range.
  const Scene scene(Room(), Flat());
  const vision::CameraRig rig{vision::CameraModel::Parse("equirect:64x32")};
  const Renderer renderer(scene, rig);
  const cv::Mat g = AnalyticAngularFlow(renderer.rays(), renderer.RenderDepth(BodyPose({0, 0, 1}, 0)),
                                        Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.7));
  for (int r = 0; r < 32; r += 5) {
    for (int c = 0; c < 64; c += 7) {
      const Eigen::Vector3d ray = renderer.rays().ray_C(r * 64 + c).cast<double>();
      const Eigen::Vector3d expect = -0.7 * Eigen::Vector3d::UnitZ().cross(ray);
      const cv::Vec3f v = g.at<cv::Vec3f>(r, c);
      EXPECT_NEAR(v[0], expect.x(), 1e-6);
      EXPECT_NEAR(v[1], expect.y(), 1e-6);
      EXPECT_NEAR(v[2], expect.z(), 1e-6);
    }
  }
}

// The panoramic flow's float atan2 against libm's in double, in all octants,
// near the axes and diagonals, and at tiny and huge magnitudes. 3.5e-7 rad:
// the polynomial's 1.1e-7, the rounding of the ratio (6e-8 rad) and of the
// folded result near pi (half an ulp of 3.1, 1.2e-7), with a little margin;
// 6e-5 px at 1024 columns.
TEST(TrueFlow, Atan2FastMatchesStdAtan2) {
  constexpr double kTol = 3.5e-7;
  double worst = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double angle = -3.14159265358979 + k * (2 * 3.14159265358979 / 20000.0);
    for (const double scale : {1e-20, 1e-3, 1.0, 7.5, 1e5}) {
      const float y = static_cast<float>(scale * std::sin(angle)), x = static_cast<float>(scale * std::cos(angle));
      const double err = std::abs(Atan2Fast(y, x) - std::atan2(double(y), double(x)));
      worst = std::max(worst, err);
      ASSERT_LT(err, kTol) << "y " << y << " x " << x;
    }
  }
  for (const float y : {0.0f, 1e-30f, -1e-30f, 1.0f, -1.0f}) {
    for (const float x : {0.0f, 1e-30f, -1e-30f, 1.0f, -1.0f}) {
      if (x == 0.0f && y == 0.0f) continue;
      EXPECT_LT(std::abs(Atan2Fast(y, x) - std::atan2(double(y), double(x))), kTol) << y << " " << x;
    }
  }
  EXPECT_EQ(Atan2Fast(0.0f, 2.0f), 0.0f);
  EXPECT_EQ(Atan2Fast(0.0f, 0.0f), 0.0f);
  RecordProperty("atan2_fast_max_error_rad", std::to_string(worst));
}

// Writing into a reused PixelFlow (filled with garbage first) gives the bits
// of a fresh one, for a panorama and a fisheye.
TEST(TrueFlow, IntoReusedOutputEqualsFresh) {
  const Scene scene(Room(), Flat());
  for (const std::string spec : {"equirect:64x32", "cylinder:64x24:60", "fisheye:48x48:200:equidistant"}) {
    const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse(spec)});
    const Eigen::Isometry3d X1 = BodyPose({0.5, 0.2, 1.2}, 0.3), X2 = BodyPose({0.7, 0.1, 1.25}, 0.4);
    const cv::Mat d1 = renderer.RenderDepth(X1), d2 = renderer.RenderDepth(X2);
    const vision::PixelFlow fresh = ComputeTrueFlow(renderer.rays(), d1, X1, X2, d2);
    vision::PixelFlow reused;
    reused.flow_px_per_frame = cv::Mat(d1.size(), CV_32FC2, cv::Scalar(7.0f, -3.0f));
    reused.valid = cv::Mat(d1.size(), CV_8UC1, cv::Scalar(99));
    ComputeTrueFlow(renderer.rays(), d1, X1, X2, d2, reused);
    EXPECT_EQ(cv::norm(fresh.flow_px_per_frame, reused.flow_px_per_frame, cv::NORM_INF), 0.0) << spec;
    EXPECT_EQ(cv::norm(fresh.valid, reused.valid, cv::NORM_INF), 0.0) << spec;
    EXPECT_GT(cv::countNonZero(fresh.valid), 0) << spec;
  }
}

TEST(TrueFlow, RejectsMismatchedDepth) {
  const Scene scene(Room(), Flat());
  const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:64x32")});
  const cv::Mat wrong(16, 32, CV_32FC1, cv::Scalar(1.0f));
  const Eigen::Isometry3d X = BodyPose({0, 0, 1}, 0);
  EXPECT_THROW(ComputeTrueFlow(renderer.rays(), wrong, X, X, scene), std::invalid_argument);
}

}  // namespace
}  // namespace wallflow::render
