// The renderer against analytic geometry: ranges to a plane and to a box from
// inside, for every camera model; textures visible; thread-count independence;
// the panorama roll identity; and what footprint filtering does to shimmer.
#include "render/renderer.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "control/frames.h"

namespace wallflow::render {
namespace {

const std::string kKbSpec =
    std::string("kb:") + WALLFLOW_SOURCE_DIR + "/data/cameras/kb_fisheye_640x480.yaml";

// Modest resolutions: each camera is checked at every pixel.
std::vector<std::string> AllSpecs() {
  return {"equirect:128x64",
          "cylinder:120x40:60",
          "fisheye:80x80:360:equidistant",
          "fisheye:80x64:200:equisolid",
          "fisheye:80x80:170:stereographic",
          "fisheye:80x80:180:orthographic",
          "pinhole:96x72:100",
          kKbSpec};
}

Mesh Quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
          const Eigen::Vector3f& d, int material, bool uvs_m = true) {
  Mesh m;
  m.name = "quad";
  m.positions_W = {a, b, c, d};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  if (uvs_m) {
    // uv in metres along the edges a->b and a->d.
    const float lu = (b - a).norm(), lv = (d - a).norm();
    m.uvs = {{0, 0}, {lu, 0}, {lu, lv}, {0, lv}};
  }
  m.material = material;
  return m;
}

/// An axis-aligned box's six inner faces, one mesh each.
std::vector<Mesh> BoxMeshes(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, int material) {
  auto P = [&](int x, int y, int z) {
    return Eigen::Vector3f(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z());
  };
  return {Quad(P(0, 0, 0), P(1, 0, 0), P(1, 1, 0), P(0, 1, 0), material),
          Quad(P(0, 0, 1), P(1, 0, 1), P(1, 1, 1), P(0, 1, 1), material),
          Quad(P(0, 0, 0), P(1, 0, 0), P(1, 0, 1), P(0, 0, 1), material),
          Quad(P(0, 1, 0), P(1, 1, 0), P(1, 1, 1), P(0, 1, 1), material),
          Quad(P(0, 0, 0), P(0, 1, 0), P(0, 1, 1), P(0, 0, 1), material),
          Quad(P(1, 0, 0), P(1, 1, 0), P(1, 1, 1), P(1, 0, 1), material)};
}

Material Procedural(std::uint32_t seed, double feature_m = 0.25) {
  Material m;
  m.name = "procedural";
  m.procedural.enabled = true;
  m.procedural.seed = seed;
  m.procedural.feature_size_m = feature_m;
  return m;
}

// Embree intersects in float: the hit distance carries ~1e-6 relative error and
// the float ray table ~6e-8 rad of direction error, which moves the range by
// range * 6e-8 * tan(incidence). 2e-5 relative / cos(incidence) bounds both with
// a wide margin and would still catch any wrong ray by far.
double RangeTol(double range, double cos_incidence) { return 2e-5 * range / cos_incidence + 1e-5; }

TEST(Renderer, DepthMatchesAnalyticPlaneForEveryCamera) {
  constexpr float kHalf = 500.0f;
  std::vector<Mesh> meshes = {Quad({-kHalf, -kHalf, 0}, {kHalf, -kHalf, 0}, {kHalf, kHalf, 0},
                                   {-kHalf, kHalf, 0}, 0)};
  const Scene scene(meshes, {Procedural(1)});
  const double height = 1.7;
  const Eigen::Isometry3d X_WB = BodyPose({0.3, -0.2, height}, 0.4, 0.1, -0.05);
  for (const auto& spec : AllSpecs()) {
    // Point fisheyes and the pinhole 60 degrees down so the floor fills them.
    vision::CameraRig rig{vision::CameraModel::Parse(spec)};
    if (!rig.model.wraps_horizontally()) {
      rig.R_BC = Eigen::AngleAxisd(1.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
    }
    const Renderer renderer(scene, rig);
    const RenderedFrame f = renderer.Render(X_WB);
    const Eigen::Matrix3d R_WC = X_WB.linear() * rig.R_BC;
    int hits = 0, misses = 0;
    for (int r = 0; r < rig.model.height(); ++r) {
      for (int c = 0; c < rig.model.width(); ++c) {
        const auto ray_C = rig.model.PixelToRay({c + 0.5, r + 0.5});
        const float depth = f.depth_m.at<float>(r, c);
        if (!ray_C) {
          EXPECT_TRUE(std::isinf(depth)) << spec;
          continue;
        }
        const Eigen::Vector3d d_W = R_WC * *ray_C;
        const double t = -height / d_W.z();
        const Eigen::Vector3d p = X_WB.translation() + t * d_W;
        const bool expect_hit = d_W.z() < 0 && std::abs(p.x()) < kHalf && std::abs(p.y()) < kHalf;
        if (expect_hit && -d_W.z() > 0.02) {
          ++hits;
          EXPECT_NEAR(depth, t, RangeTol(t, -d_W.z())) << spec << " pixel " << c << "," << r;
          EXPECT_EQ(f.textured.at<std::uint8_t>(r, c), 255);
        } else if (d_W.z() > 0.0) {
          ++misses;
          EXPECT_TRUE(std::isinf(depth)) << spec << " pixel " << c << "," << r;
          EXPECT_EQ(f.textured.at<std::uint8_t>(r, c), 0);
          // Sky is flat grey 0.8 * 255.
          EXPECT_EQ(f.grey.at<std::uint8_t>(r, c), 204);
        }
      }
    }
    EXPECT_GT(hits, 100) << spec;
    if (rig.model.wraps_horizontally()) {
      EXPECT_GT(misses, 100) << spec;
    }
  }
}

TEST(Renderer, DepthMatchesAnalyticBoxFromInsideForEveryCamera) {
  const Eigen::Vector3f lo(-2.0f, -1.5f, 0.0f), hi(3.0f, 2.5f, 2.7f);
  const Scene scene(BoxMeshes(lo, hi, 0), {Procedural(2)});
  const Eigen::Isometry3d X_WB = BodyPose({0.7, 0.4, 1.1}, -2.3, 0.2, 0.3);
  for (const auto& spec : AllSpecs()) {
    vision::CameraRig rig{vision::CameraModel::Parse(spec)};
    rig.R_BC = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Renderer renderer(scene, rig);
    const cv::Mat depth = renderer.RenderDepth(X_WB);
    const Eigen::Matrix3d R_WC = X_WB.linear() * rig.R_BC;
    const Eigen::Vector3d p = X_WB.translation();
    int checked = 0;
    for (int r = 0; r < rig.model.height(); ++r) {
      for (int c = 0; c < rig.model.width(); ++c) {
        const auto ray_C = rig.model.PixelToRay({c + 0.5, r + 0.5});
        if (!ray_C) continue;
        const Eigen::Vector3d d = R_WC * *ray_C;
        // Slab exit from inside: the nearest face along the ray.
        double t = std::numeric_limits<double>::infinity();
        int axis = 0;
        for (int k = 0; k < 3; ++k) {
          if (d[k] == 0.0) continue;
          const double tk = ((d[k] > 0 ? hi[k] : lo[k]) - p[k]) / d[k];
          if (tk < t) { t = tk; axis = k; }
        }
        const double cos_inc = std::abs(d[axis]);
        ++checked;
        EXPECT_NEAR(depth.at<float>(r, c), t, RangeTol(t, std::max(cos_inc, 0.05)))
            << spec << " pixel " << c << "," << r;
      }
    }
    EXPECT_GT(checked, 1000) << spec;
  }
}

TEST(Renderer, ImageTextureShowsWhereTheTexturedFaceIsSeen) {
  // A 64x64 checkerboard of 8-texel squares on a 2 m wall at x = 3, seen by a
  // pinhole camera; a flat-albedo wall behind the camera for contrast.
  cv::Mat checker(64, 64, CV_8UC3);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c)
      checker.at<cv::Vec3b>(r, c) = ((r / 8 + c / 8) % 2) ? cv::Vec3b(230, 230, 230) : cv::Vec3b(20, 20, 20);
  Material tex;
  tex.name = "checker";
  tex.texture = std::make_shared<const cv::Mat>(checker);
  Mesh wall = Quad({3, 1, 0}, {3, -1, 0}, {3, -1, 2}, {3, 1, 2}, 0, false);
  wall.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  Material flat;
  flat.name = "flat";
  flat.textureless = true;
  Mesh back = Quad({-3, 1, 0}, {-3, -1, 0}, {-3, -1, 2}, {-3, 1, 2}, 1, false);
  const Scene scene({wall, back}, {tex, flat});
  const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:256x128")});
  const RenderedFrame f = renderer.Render(BodyPose({0, 0, 1}, 0.0));
  // The textured wall spans azimuth +-18 degrees ahead: columns ~115..141.
  const cv::Rect ahead(118, 54, 20, 20), behind(0, 54, 8, 20);
  double lo, hi;
  cv::minMaxLoc(f.grey(ahead), &lo, &hi);
  EXPECT_GT(hi - lo, 100.0) << "checkerboard should span dark and light";
  EXPECT_EQ(cv::countNonZero(f.textured(ahead)), ahead.area());
  cv::minMaxLoc(f.grey(behind), &lo, &hi);
  EXPECT_LE(hi - lo, 1.0) << "flat wall must be flat";
  EXPECT_EQ(cv::countNonZero(f.textured(behind)), 0);
  // Texture orientation (t = 0 at the image's bottom): the wall's bottom-left
  // corner (uv 0,0; seen at the left, low) shows image row 63, column 0: dark
  // iff ((63/8) + 0) % 2 == 1 -> light. Sample just inside that corner.
  const Eigen::Vector3d corner = Eigen::Vector3d(3.0, 0.95, 0.05 - 1.0).normalized();
  const auto uv = renderer.rays().model().RayToPixel(corner);
  ASSERT_TRUE(uv.has_value());
  EXPECT_GT(f.grey.at<std::uint8_t>(int(uv->y()), int(uv->x())), 120);
}

Scene RoomScene() {
  std::vector<Mesh> meshes = BoxMeshes({-4, -3, 0}, {5, 3, 3}, 0);
  meshes.push_back(Quad({1, -0.5, 0}, {1, 0.5, 0}, {1, 0.5, 1.5}, {1, -0.5, 1.5}, 1));  // a pillar face
  Material flat;
  flat.textureless = true;
  flat.albedo_rgb = {0.9f, 0.5f, 0.2f};
  return Scene(meshes, {Procedural(3, 0.3), flat});
}

TEST(Renderer, IdenticalBitsAcrossThreadCounts) {
  const Scene scene = RoomScene();
  const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:256x128")});
  const Eigen::Isometry3d X_WB = BodyPose({0.2, 0.1, 1.2}, 0.7, 0.05, 0.0);
  RenderedFrame one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = renderer.Render(X_WB);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = renderer.Render(X_WB);
  }
  EXPECT_EQ(cv::norm(one.bgr, two.bgr, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(one.grey, two.grey, cv::NORM_INF), 0.0);
  EXPECT_EQ(std::memcmp(one.depth_m.data, two.depth_m.data, one.depth_m.total() * 4), 0);
  EXPECT_EQ(cv::norm(one.textured, two.textured, cv::NORM_INF), 0.0);
}

// The AVX2 and AVX-512 shading kernels are transcriptions of the portable one
// (same operations, same order, no FMA; their shortcuts skip only work whose
// result is known), so the images must agree bit for bit: every lane kind in
// one view (two procedural tiles, a flat wall, an image texture, sky through an
// open ceiling: groups of misses, which the kernels write as constants, and
// groups mixing sky and wall; triangle edges inside packets; magnified and
// minified footprints), with and without footprint filtering, on a panorama
// (whole 16-pixel rows, written straight into the images) and a fisheye (ragged
// packets at the image circle, staged). On a CPU without AVX2 (AVX-512) the
// SIMD renders take the portable (AVX2) path and show nothing new.
TEST(Renderer, SimdKernelMatchesPortable) {
  std::vector<Mesh> meshes = BoxMeshes({-4, -3, 0}, {5, 3, 3}, 0);
  meshes.erase(meshes.begin() + 1);  // No ceiling: sky above.
  meshes.push_back(Quad({1, -0.5, 0}, {1, 0.5, 0}, {1, 0.5, 1.5}, {1, -0.5, 1.5}, 1));
  meshes.push_back(Quad({-1, 1.0, 0}, {-1, 2.0, 0}, {-1, 2.0, 2.0}, {-1, 1.0, 2.0}, 2));
  meshes.push_back(Quad({2, -2.0, 0.2}, {2, -1.0, 0.2}, {2, -1.0, 1.8}, {2, -2.0, 1.8}, 3));
  Material flat;
  flat.textureless = true;
  flat.albedo_rgb = {0.9f, 0.5f, 0.2f};
  Material image;
  cv::Mat checker(16, 16, CV_8UC3);
  for (int r = 0; r < 16; ++r) {
    for (int c = 0; c < 16; ++c) checker.at<cv::Vec3b>(r, c) = ((r / 4 + c / 4) % 2) ? cv::Vec3b(250, 40, 90) : cv::Vec3b(10, 200, 30);
  }
  image.texture = std::make_shared<const cv::Mat>(checker);
  const Scene scene(meshes, {Procedural(3, 0.3), Procedural(7, 0.1), flat, image});
  // The second pose is 0.1 m from the x = 5 wall (feature 0.3 m: 213 texels
  // per metre): on a 256-wide panorama (0.0245 rad pixels) a footprint is
  // under one texel within 0.19 m, so the nearest patch is magnified (level 0
  // only), ringed by groups whose lanes straddle levels.
  const std::vector<Eigen::Vector3d> positions = {{0.2, 0.1, 1.2}, {4.9, 0.1, 1.2}};
  for (const std::string spec : {"equirect:256x128", "fisheye:96x96:200:equisolid"}) {
    for (const bool filter : {true, false}) {
      for (const Eigen::Vector3d& p_WB : positions) {
        RenderOptions simd, avx2, portable;
        simd.filter_textures = avx2.filter_textures = portable.filter_textures = filter;
        avx2.avx512 = false;
        portable.simd = false;
        const vision::CameraRig rig{vision::CameraModel::Parse(spec)};
        const Renderer a(scene, rig, simd), b(scene, rig, portable), c(scene, rig, avx2);
        const Eigen::Isometry3d X_WB = BodyPose(p_WB, 0.7, 0.05, 0.02);
        const RenderedFrame fa = a.Render(X_WB), fb = b.Render(X_WB), fc = c.Render(X_WB);
        const std::string what = spec + (filter ? " filtered" : " unfiltered") + " at x = " + std::to_string(p_WB.x());
        for (const RenderedFrame* f : {&fa, &fc}) {
          const std::string kernel = what + (f == &fa ? " (AVX-512 where the CPU has it)" : " (AVX2)");
          EXPECT_EQ(cv::norm(f->bgr, fb.bgr, cv::NORM_INF), 0.0) << kernel;
          EXPECT_EQ(cv::norm(f->grey, fb.grey, cv::NORM_INF), 0.0) << kernel;
          EXPECT_EQ(std::memcmp(f->depth_m.data, fb.depth_m.data, fb.depth_m.total() * 4), 0) << kernel;
          EXPECT_EQ(cv::norm(f->textured, fb.textured, cv::NORM_INF), 0.0) << kernel;
        }
        // The view really holds every kind of lane.
        double lo, hi;
        cv::minMaxLoc(fa.grey, &lo, &hi);
        EXPECT_GT(hi - lo, 100.0) << what;
        EXPECT_GT(cv::countNonZero(fa.depth_m == std::numeric_limits<float>::infinity()), 0) << what;
        if (p_WB.x() > 4.0) {
          EXPECT_GT(cv::countNonZero(fa.depth_m < 0.15f), 0) << what;
        }
      }
    }
  }
}

// Rendering into a reused frame (filled with garbage first, including the
// pixels outside a fisheye's circle) gives the bits of a fresh Render.
TEST(Renderer, IntoReusedFrameEqualsFresh) {
  const Scene scene = RoomScene();
  for (const std::string spec : {"equirect:96x48", "fisheye:64x64:200:equisolid"}) {
    const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse(spec)});
    const Eigen::Isometry3d X_WB = BodyPose({0.2, 0.1, 1.2}, 0.7, 0.05, 0.0);
    const RenderedFrame fresh = renderer.Render(X_WB);
    const cv::Size size = fresh.grey.size();
    RenderedFrame reused{cv::Mat(size, CV_8UC3, cv::Scalar(1, 2, 3)), cv::Mat(size, CV_8UC1, cv::Scalar(4)),
                         cv::Mat(size, CV_32FC1, cv::Scalar(5.0f)), cv::Mat(size, CV_8UC1, cv::Scalar(6))};
    const std::uint8_t* before = reused.bgr.data;
    renderer.Render(X_WB, reused);
    EXPECT_EQ(reused.bgr.data, before) << "buffers of the right size are reused";
    EXPECT_EQ(cv::norm(fresh.bgr, reused.bgr, cv::NORM_INF), 0.0) << spec;
    EXPECT_EQ(cv::norm(fresh.grey, reused.grey, cv::NORM_INF), 0.0) << spec;
    EXPECT_EQ(std::memcmp(fresh.depth_m.data, reused.depth_m.data, fresh.depth_m.total() * 4), 0) << spec;
    EXPECT_EQ(cv::norm(fresh.textured, reused.textured, cv::NORM_INF), 0.0) << spec;
    cv::Mat depth(size, CV_32FC1, cv::Scalar(5.0f));
    renderer.RenderDepth(X_WB, depth);
    EXPECT_EQ(std::memcmp(fresh.depth_m.data, depth.data, depth.total() * 4), 0) << spec;
  }
}

// BoB's roll test: yawing by one column's angle (2 pi / W) shifts an equirect
// panorama by exactly one column to the right.
TEST(Renderer, YawByOneColumnRollsThePanorama) {
  const Scene scene = RoomScene();
  constexpr int kW = 256, kH = 128;
  const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:256x128")});
  const double yaw = 0.37;
  const RenderedFrame a = renderer.Render(BodyPose({0.2, 0.1, 1.2}, yaw));
  const RenderedFrame b = renderer.Render(BodyPose({0.2, 0.1, 1.2}, yaw + kTwoPi / kW));
  int grey_off = 0, depth_off = 0;
  for (int r = 0; r < kH; ++r) {
    for (int c = 0; c < kW; ++c) {
      const int c_rolled = (c + 1) % kW;
      // The two rays agree to float rounding (~1e-7 rad): the grey level may
      // flip by one where it sits on a rounding boundary, and a ray on a corner
      // or silhouette may land on the other face.
      if (std::abs(int(a.grey.at<std::uint8_t>(r, c)) - int(b.grey.at<std::uint8_t>(r, c_rolled))) > 1) {
        ++grey_off;
      }
      const float da = a.depth_m.at<float>(r, c), db = b.depth_m.at<float>(r, c_rolled);
      if (!(std::abs(da - db) <= 1e-4f * da)) ++depth_off;
    }
  }
  EXPECT_LE(grey_off, kW * kH / 1000);
  EXPECT_LE(depth_off, kW * kH / 1000);
}

// Shimmer is false flow: move the camera by a sub-pixel step while looking at a
// distant finely textured floor. With footprint filtering the image changes
// little; without, level-0 sampling aliases and the far floor flickers.
TEST(Renderer, FootprintFilteringSuppressesShimmer) {
  const float half = 200.0f;
  const Scene scene({Quad({-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}, 0)},
                    {Procedural(4, 0.1)});
  const vision::CameraRig rig{vision::CameraModel::Parse("equirect:256x128")};
  RenderOptions aliased;
  aliased.filter_textures = false;
  const Renderer filtered_r(scene, rig), aliased_r(scene, rig, aliased);
  // 2 mm forward: the far floor (rows just below the horizon, 10..100 m away)
  // moves by < 0.01 px, so any change there is shimmer.
  const Eigen::Isometry3d X1 = BodyPose({0, 0, 1.5}, 0.0), X2 = BodyPose({0.002, 0, 1.5}, 0.0);
  auto shimmer = [&](const Renderer& r) {
    const RenderedFrame a = r.Render(X1), b = r.Render(X2);
    const cv::Rect far_rows(0, 65, 256, 4);  // 0.7..2.1 degrees below the horizon.
    cv::Mat ga, gb;
    a.grey(far_rows).convertTo(ga, CV_32F);
    b.grey(far_rows).convertTo(gb, CV_32F);
    return cv::norm(ga, gb, cv::NORM_L2) / std::sqrt(double(far_rows.area()));
  };
  const double s_filtered = shimmer(filtered_r), s_aliased = shimmer(aliased_r);
  EXPECT_LT(s_filtered, 1.0) << "grey levels RMS";
  EXPECT_GT(s_aliased, 4.0 * s_filtered) << "filtered " << s_filtered << " aliased " << s_aliased;
  RecordProperty("shimmer_filtered_grey_rms", std::to_string(s_filtered));
  RecordProperty("shimmer_aliased_grey_rms", std::to_string(s_aliased));
}

TEST(Renderer, RejectsNonFinitePose) {
  const Scene scene = RoomScene();
  const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:32x16")});
  Eigen::Isometry3d X = BodyPose({0, 0, 1}, 0.0);
  X.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(renderer.Render(X), std::invalid_argument);
}

TEST(Renderer, BodyPoseFollowsFluConventions) {
  const Eigen::Isometry3d X = BodyPose({1, 2, 3}, kPi / 2, 0.0, 0.0);
  // Yaw +90 degrees: body forward is world +y.
  EXPECT_LT((X.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  // Positive pitch lifts the nose; positive roll lowers the right side (-y_B).
  const Eigen::Isometry3d P = BodyPose({0, 0, 0}, 0.0, 0.3, 0.0);
  EXPECT_NEAR((P.linear() * Eigen::Vector3d::UnitX()).z(), std::sin(0.3), 1e-12);
  const Eigen::Isometry3d R = BodyPose({0, 0, 0}, 0.0, 0.0, 0.3);
  EXPECT_NEAR((R.linear() * -Eigen::Vector3d::UnitY()).z(), -std::sin(0.3), 1e-12);
}

}  // namespace
}  // namespace wallflow::render
