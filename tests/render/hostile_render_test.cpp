// The renderer on texture coordinates a hostile or mistaken scene can carry:
// far beyond what a float resolves, non-finite, or a procedural feature far
// below a texel. Textures repeat with period 1, so a coordinate shifted by an
// integer must render the same pixels as the unshifted one.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "control/frames.h"
#include "render/renderer.h"

namespace wallflow::render {
namespace {

Mesh Wall(float half_m, const Eigen::Vector2f& uv) {
  Mesh m;
  m.name = "wall";
  m.positions_W = {{3, half_m, -half_m}, {3, -half_m, -half_m}, {3, -half_m, half_m}, {3, half_m, half_m}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.uvs = {uv, uv, uv, uv};
  return m;
}

Material Checker() {
  cv::Mat checker(64, 64, CV_8UC3);
  for (int r = 0; r < 64; ++r) {
    for (int c = 0; c < 64; ++c) {
      checker.at<cv::Vec3b>(r, c) = ((r / 8 + c / 8) % 2) ? cv::Vec3b(230, 230, 230) : cv::Vec3b(20, 20, 20);
    }
  }
  Material tex;
  tex.name = "checker";
  tex.texture = std::make_shared<const cv::Mat>(checker);
  return tex;
}

cv::Mat RenderGrey(const Mesh& wall, const Material& material) {
  const Scene scene({wall}, {material});
  const Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:128x64")});
  return renderer.Render(BodyPose({0, 0, 0}, 0.0)).grey.clone();
}

TEST(HostileTexCoords, IntegerShiftBeyondFloatRangeRendersAsUnshifted) {
  // 2^40 is exact in float; the texture repeats every unit.
  const float big = std::ldexp(1.0f, 40);
  const Eigen::Vector2f at(0.3125f, 0.5625f);  // Exact binary fractions.
  const cv::Mat reference = RenderGrey(Wall(1.0f, at), Checker());
  for (const Eigen::Vector2f& shift : {Eigen::Vector2f(big, 0), Eigen::Vector2f(0, -big),
                                      Eigen::Vector2f(big, big)}) {
    // At 2^40 the fraction is lost in float: shift a whole-number coordinate.
    const cv::Mat shifted = RenderGrey(Wall(1.0f, shift), Checker());
    const cv::Mat origin = RenderGrey(Wall(1.0f, {0, 0}), Checker());
    EXPECT_EQ(cv::countNonZero(shifted != origin), 0) << shift.transpose();
  }
  EXPECT_GT(cv::countNonZero(reference != RenderGrey(Wall(1.0f, {0, 0}), Checker())), 0)
      << "the test's two coordinates must differ in appearance";
}

TEST(HostileTexCoords, NonFiniteCoordinatesRenderFlatInsteadOfCrashing) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const Eigen::Vector2f& uv : {Eigen::Vector2f(nan, 0), Eigen::Vector2f(0, inf),
                                   Eigen::Vector2f(-inf, nan)}) {
    Mesh wall = Wall(1.0f, uv);
    const cv::Mat grey = RenderGrey(wall, Checker());
    // Every pixel on the wall is one texel's value of the checker (sampled at a
    // single point): one grey level over the whole wall.
    const cv::Rect ahead(58, 26, 12, 12);
    double lo = 0, hi = 0;
    cv::minMaxLoc(grey(ahead), &lo, &hi);
    EXPECT_LE(hi - lo, 1.0) << uv.transpose();
  }
}

TEST(HostileTexCoords, ProceduralFeatureFarBelowATexelOnALargeWall) {
  // 1e-9 m features on a 200 m wall: 2.5e10 tile periods across it, beyond
  // int32 in texel units. The wall must render (any grey level), not crash.
  Mesh wall = Wall(100.0f, {0, 0});
  wall.uvs = {{0, 0}, {200, 0}, {200, 200}, {0, 200}};
  Material m;
  m.name = "tiny";
  m.procedural.enabled = true;
  m.procedural.feature_size_m = 1e-9;
  const cv::Mat grey = RenderGrey(wall, m);
  EXPECT_EQ(grey.rows, 64);
}

}  // namespace
}  // namespace wallflow::render
