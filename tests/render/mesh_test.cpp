#include "render/mesh.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wallflow::render {
namespace {

// Cut points are interpolated in double from float vertices.
constexpr double kTol_m = 1e-6;

/// Axis-aligned box [x0, x1] x [y0, y1] x [z0, z1] as 12 triangles (written here,
/// independently of the worlds' primitives).
Mesh Box(double x0, double x1, double y0, double y1, double z0, double z1) {
  Mesh m;
  m.name = "box";
  for (int i = 0; i < 8; ++i) {
    m.positions_W.emplace_back(static_cast<float>((i & 1) ? x1 : x0),
                               static_cast<float>((i & 2) ? y1 : y0),
                               static_cast<float>((i & 4) ? z1 : z0));
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

double DistanceToRectangleOutline(const Eigen::Vector2d& p, double x0, double x1, double y0,
                                  double y1) {
  const auto seg = [&](Eigen::Vector2d a, Eigen::Vector2d b) {
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (a + t * (b - a) - p).norm();
  };
  return std::min({seg({x0, y0}, {x1, y0}), seg({x1, y0}, {x1, y1}), seg({x1, y1}, {x0, y1}),
                   seg({x0, y1}, {x0, y0})});
}

TEST(SliceAtHeight, BoxGivesItsRectangularOutline) {
  const double x0 = -1.0, x1 = 2.0, y0 = 0.5, y1 = 1.5;
  const std::vector<Mesh> meshes = {Box(x0, x1, y0, y1, 0.0, 3.0)};
  for (double h : {0.3, 1.0, 2.7}) {
    const auto segs = SliceAtHeight(meshes, h);
    // Each of the four side faces is two triangles, each cut once.
    ASSERT_EQ(segs.size(), 8u) << h;
    double length = 0.0;
    for (const auto& s : segs) {
      EXPECT_EQ(s.mesh, 0);
      EXPECT_LT(DistanceToRectangleOutline(s.a_W, x0, x1, y0, y1), kTol_m);
      EXPECT_LT(DistanceToRectangleOutline(s.b_W, x0, x1, y0, y1), kTol_m);
      // On one side: a segment never cuts across the inside.
      EXPECT_LT(DistanceToRectangleOutline(0.5 * (s.a_W + s.b_W), x0, x1, y0, y1), kTol_m);
      length += (s.b_W - s.a_W).norm();
    }
    EXPECT_NEAR(length, 2.0 * ((x1 - x0) + (y1 - y0)), 1e-5) << h;
    // Every corner of the outline is an end point of some segment.
    for (const Eigen::Vector2d& c : {Eigen::Vector2d(x0, y0), Eigen::Vector2d(x1, y0),
                                    Eigen::Vector2d(x1, y1), Eigen::Vector2d(x0, y1)}) {
      double best = 1e9;
      for (const auto& s : segs) best = std::min({best, (s.a_W - c).norm(), (s.b_W - c).norm()});
      EXPECT_LT(best, kTol_m);
    }
  }
}

TEST(SliceAtHeight, OutsideTheBoxOrOnAFlatFaceGivesNoArea) {
  const std::vector<Mesh> meshes = {Box(0, 1, 0, 1, 0, 1)};
  EXPECT_TRUE(SliceAtHeight(meshes, 1.5).empty());
  EXPECT_TRUE(SliceAtHeight(meshes, -0.1).empty());
  // At the top face's height the side faces' top edges lie in the plane: the
  // outline again (the horizontal top face itself adds nothing).
  const auto top = SliceAtHeight(meshes, 1.0);
  double length = 0.0;
  for (const auto& s : top) length += (s.b_W - s.a_W).norm();
  EXPECT_NEAR(length, 4.0, 1e-6);
}

TEST(SliceAtHeight, SlantedTriangleCutAtTheRightPlace) {
  Mesh m;
  m.name = "slant";
  m.positions_W = {{0, 0, 0}, {4, 0, 2}, {0, 4, 2}};
  m.triangles = {{0, 1, 2}};
  const auto segs = SliceAtHeight({m}, 1.0);
  ASSERT_EQ(segs.size(), 1u);
  // z = 1 is halfway up both slanted edges: (2, 0) and (0, 2).
  const Eigen::Vector2d a = segs[0].a_W, b = segs[0].b_W;
  const bool ordered = (a - Eigen::Vector2d(2, 0)).norm() < kTol_m;
  EXPECT_LT(((ordered ? a : b) - Eigen::Vector2d(2, 0)).norm(), kTol_m);
  EXPECT_LT(((ordered ? b : a) - Eigen::Vector2d(0, 2)).norm(), kTol_m);
}

}  // namespace
}  // namespace wallflow::render
