#include "render/scene.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <thread>

namespace wallflow::render {
namespace {

using ::testing::HasSubstr;

// Embree works in 32-bit floats: a range of ~10 m carries ~1e-6 m of rounding
// in the hit distance (a few ulps of the ray parameter and the vertices).
constexpr double kRangeTol_m = 2e-5;
// Clearance: closest point computed in float from float vertices, ~1e-6 m at 10 m.
constexpr double kClearanceTol_m = 2e-5;

/// Square quad in the plane z = z0, half-size h, two triangles.
Mesh GroundQuad(float z0, float h, const std::string& name = "ground") {
  Mesh m;
  m.name = name;
  m.positions_W = {{-h, -h, z0}, {h, -h, z0}, {h, h, z0}, {-h, h, z0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

/// Axis-aligned box with centre c and half-extents e, 12 outward-wound triangles.
Mesh Box(const Eigen::Vector3f& c, const Eigen::Vector3f& e, const std::string& name = "box") {
  Mesh m;
  m.name = name;
  for (int i = 0; i < 8; ++i) {
    m.positions_W.push_back(c + Eigen::Vector3f((i & 1) ? e.x() : -e.x(), (i & 2) ? e.y() : -e.y(),
                                                (i & 4) ? e.z() : -e.z()));
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.push_back({q[0], q[1], q[2]});
    m.triangles.push_back({q[0], q[2], q[3]});
  }
  return m;
}

/// Distance from p to the solid axis-aligned box (0 inside): the independent
/// closed form the point query is checked against from outside.
double DistanceToBox(const Eigen::Vector3d& p, const Eigen::Vector3d& c, const Eigen::Vector3d& e) {
  return ((p - c).cwiseAbs() - e).cwiseMax(0.0).norm();
}

TEST(Scene, RangeToPlaneIsDistanceOverCosine) {
  const Scene scene({GroundQuad(0.0f, 1000.0f)}, {});
  const double h = 1.7;
  for (double angle_deg = 0.0; angle_deg < 85.0; angle_deg += 5.0) {
    const double a = angle_deg * M_PI / 180.0;
    for (double az = 0.0; az < 2 * M_PI; az += 0.7) {
      const Eigen::Vector3d dir(std::sin(a) * std::cos(az), std::sin(a) * std::sin(az), -std::cos(a));
      const auto hit = scene.Intersect({0.3, -0.2, h}, dir);
      ASSERT_TRUE(hit.has_value()) << "angle " << angle_deg;
      EXPECT_NEAR(hit->range_m, h / std::cos(a), kRangeTol_m * (1.0 / std::cos(a)))
          << "angle " << angle_deg << " az " << az;
      EXPECT_EQ(hit->mesh, 0u);
      EXPECT_NEAR(std::abs(hit->normal_W.normalized().z()), 1.0, 1e-6);
    }
  }
}

TEST(Scene, RayAwayFromPlaneEscapesAndMaxRangeCuts) {
  const Scene scene({GroundQuad(0.0f, 10.0f)}, {});
  EXPECT_FALSE(scene.Intersect({0, 0, 1}, {0, 0, 1}).has_value());
  EXPECT_FALSE(scene.Intersect({0, 0, 1}, {0, 0, -1}, 0.99).has_value());
  EXPECT_TRUE(scene.Intersect({0, 0, 1}, {0, 0, -1}, 1.01).has_value());
  std::vector<Eigen::Vector3f> dirs = {{0, 0, 1}, {0, 0, -1}};
  std::vector<float> r(2);
  scene.Ranges({0, 0, 1}, dirs, r);
  EXPECT_TRUE(std::isinf(r[0]) && r[0] > 0);
  EXPECT_NEAR(r[1], 1.0, kRangeTol_m);
}

TEST(Scene, BoxFacesHitAtAnalyticRange) {
  const Eigen::Vector3f c(2.0f, -1.0f, 0.5f), e(0.5f, 1.0f, 1.5f);
  const Scene scene({Box(c, e)}, {});
  // From a point outside each face, a ray through the box centre region meets the
  // face at (distance to the face plane) / cos(angle to the face normal).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-0.3, 0.3);
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      for (int trial = 0; trial < 20; ++trial) {
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n[axis] = sign;
        const double dist = 3.0;
        const Eigen::Vector3d p = c.cast<double>() + n * (e[axis] + dist);
        // Aim at a random point of the face, inside it by a margin.
        Eigen::Vector3d target = c.cast<double>() + n * e[axis];
        for (int k = 0; k < 3; ++k) {
          if (k != axis) target[k] += uni(rng) * e[k];
        }
        const Eigen::Vector3d dir = (target - p).normalized();
        const double cos_angle = -dir.dot(n);
        const auto hit = scene.Intersect(p, dir);
        ASSERT_TRUE(hit.has_value());
        EXPECT_NEAR(hit->range_m, dist / cos_angle, kRangeTol_m) << "axis " << axis << sign;
        // Barycentrics reproduce the hit point on the reported triangle.
        const Mesh& m = scene.meshes()[hit->mesh];
        const Eigen::Vector3i t = m.triangles[hit->triangle];
        const Eigen::Vector3d q =
            ((1 - hit->bary_u - hit->bary_v) * m.positions_W[t[0]] +
             hit->bary_u * m.positions_W[t[1]] + hit->bary_v * m.positions_W[t[2]])
                .cast<double>();
        EXPECT_LT((q - target).norm(), 1e-4);
        EXPECT_NEAR(std::abs(hit->normal_W.normalized().cast<double>().dot(n)), 1.0, 1e-6);
      }
    }
  }
}

TEST(Scene, ClearanceToPlaneEdgeAndCornerOfBox) {
  const Eigen::Vector3d c(1.0, 2.0, 3.0), e(0.5, 0.75, 1.0);
  const Scene scene({Box(c.cast<float>(), e.cast<float>())}, {});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(-4.0, 4.0);
  int outside = 0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d p = c + Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
    const double ref = DistanceToBox(p, c, e);
    if (ref == 0.0) continue;  // Inside: the surface distance has another closed form.
    ++outside;
    EXPECT_NEAR(scene.Clearance(p), ref, kClearanceTol_m) << p.transpose();
  }
  EXPECT_GT(outside, 300);
  // Deliberate cases: in front of a face, beside an edge, off a corner.
  EXPECT_NEAR(scene.Clearance(c + Eigen::Vector3d(0.5 + 0.8, 0.1, -0.2)), 0.8, kClearanceTol_m);
  EXPECT_NEAR(scene.Clearance(c + Eigen::Vector3d(0.5 + 0.3, 0.75 + 0.4, 0.0)), 0.5,
              kClearanceTol_m);
  EXPECT_NEAR(scene.Clearance(c + Eigen::Vector3d(0.5 + 1, 0.75 + 2, 1 + 2)), 3.0,
              kClearanceTol_m);
  // From inside, the nearest face: min over axes of e - |p - c|.
  EXPECT_NEAR(scene.Clearance(c + Eigen::Vector3d(0.1, 0.0, 0.0)), 0.4, kClearanceTol_m);
  // Radius cut: nothing within 0.7 m of a point 0.8 m from the face.
  EXPECT_TRUE(std::isinf(scene.Clearance(c + Eigen::Vector3d(1.3, 0, 0), 0.7)));
  EXPECT_NEAR(scene.Clearance(c + Eigen::Vector3d(1.3, 0, 0), 0.9), 0.8, kClearanceTol_m);
}

TEST(Scene, ClearanceToPlaneIsHeight) {
  const Scene scene({GroundQuad(-0.5f, 50.0f)}, {});
  for (double z : {0.01, 0.3, 1.0, 7.5}) {
    EXPECT_NEAR(scene.Clearance({1.0, -3.0, z - 0.5}), z, kClearanceTol_m);
    EXPECT_NEAR(scene.Clearance({1.0, -3.0, -z - 0.5}), z, kClearanceTol_m);
  }
}

/// A closed room with a box inside: every ray hits something.
Scene RoomScene() {
  std::vector<Mesh> meshes = {Box({0, 0, 1.5f}, {6, 4, 1.5f}, "room"),
                              Box({2, 1, 1}, {0.5f, 0.3f, 1}, "pillar")};
  return Scene(std::move(meshes), {});
}

std::vector<Eigen::Vector3f> RandomDirections(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g;
  std::vector<Eigen::Vector3f> dirs;
  for (int i = 0; i < n; ++i) dirs.push_back(Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
  return dirs;
}

TEST(Scene, PacketRangesEqualSingleRayBitForBit) {
  const Scene scene = RoomScene();
  // 83 rays: five full packets and a partial one.
  const auto dirs = RandomDirections(83, 11);
  std::vector<float> ranges(dirs.size());
  for (const Eigen::Vector3d& origin : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(-3.3, 2.1, 0.4),
                                       Eigen::Vector3d(1.2, 1.0, 1.9)}) {
    scene.Ranges(origin, dirs, ranges);
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const auto hit = scene.Intersect(origin.cast<float>().cast<double>(), dirs[i].cast<double>());
      ASSERT_TRUE(hit.has_value());
      EXPECT_EQ(ranges[i], hit->range_m) << "ray " << i;
    }
  }
}

TEST(Scene, IntersectManyMatchesIntersect) {
  const Scene scene = RoomScene();
  const auto dirs = RandomDirections(50, 5);
  std::vector<Eigen::Vector3f> origins;
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> ux(-5, 5), uy(-3, 3), uz(0.2f, 2.8f);
  for (std::size_t i = 0; i < dirs.size(); ++i) origins.emplace_back(ux(rng), uy(rng), uz(rng));
  origins[7] = {0, 0, 100};  // outside the room, pointing anywhere: may escape
  std::vector<std::optional<Hit>> hits(dirs.size());
  scene.IntersectMany(origins, dirs, hits);
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const auto ref = scene.Intersect(origins[i].cast<double>(), dirs[i].cast<double>());
    ASSERT_EQ(ref.has_value(), hits[i].has_value()) << i;
    if (!ref) continue;
    EXPECT_EQ(ref->range_m, hits[i]->range_m);
    EXPECT_EQ(ref->mesh, hits[i]->mesh);
    EXPECT_EQ(ref->triangle, hits[i]->triangle);
    EXPECT_EQ(ref->bary_u, hits[i]->bary_u);
    EXPECT_EQ(ref->bary_v, hits[i]->bary_v);
  }
}

// The structure-of-arrays packet of the renderer against single rays, from one
// origin, with a partly filled last packet (lanes >= n stay misses).
TEST(Scene, IntersectPacketMatchesIntersect) {
  const Scene scene = RoomScene();
  const auto dirs = RandomDirections(40, 11);
  const Eigen::Vector3f origin(0.5f, -0.3f, 1.2f);
  for (std::size_t start = 0; start < dirs.size(); start += 16) {
    const int n = static_cast<int>(std::min<std::size_t>(16, dirs.size() - start));
    RayPacket16 rays;
    for (int k = 0; k < n; ++k) {
      rays.dir_x[k] = dirs[start + k].x();
      rays.dir_y[k] = dirs[start + k].y();
      rays.dir_z[k] = dirs[start + k].z();
    }
    HitPacket16 hits;
    scene.IntersectPacket(origin, rays, n, hits);
    for (int k = 0; k < 16; ++k) {
      if (k >= n) {
        EXPECT_EQ(hits.mesh[k], HitPacket16::kNoHit) << "unused lane " << k;
        continue;
      }
      const auto ref = scene.Intersect(origin.cast<double>(), dirs[start + k].cast<double>());
      ASSERT_EQ(ref.has_value(), hits.mesh[k] != HitPacket16::kNoHit) << start + k;
      if (!ref) {
        EXPECT_EQ(hits.range_m[k], std::numeric_limits<float>::infinity());
        continue;
      }
      EXPECT_EQ(ref->range_m, hits.range_m[k]);
      EXPECT_EQ(ref->mesh, hits.mesh[k]);
      EXPECT_EQ(ref->triangle, hits.triangle[k]);
      EXPECT_EQ(ref->bary_u, hits.bary_u[k]);
      EXPECT_EQ(ref->bary_v, hits.bary_v[k]);
    }
  }
}

TEST(Scene, QueriesAreThreadSafeAndDeterministic) {
  const Scene scene = RoomScene();
  const auto dirs = RandomDirections(80, 1);
  std::vector<float> ref(dirs.size());
  scene.Ranges({0.5, -0.5, 1.0}, dirs, ref);
  std::vector<std::vector<float>> out(2, std::vector<float>(dirs.size()));
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 200; ++k) scene.Ranges({0.5, -0.5, 1.0}, dirs, out[t]);
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(out[0], ref);
  EXPECT_EQ(out[1], ref);
}

TEST(Scene, SegmentBlocked) {
  const Scene scene({Box({0, 0, 0}, {1, 1, 1})}, {});
  EXPECT_TRUE(scene.SegmentBlocked({-3, 0, 0}, {3, 0, 0}));
  EXPECT_TRUE(scene.SegmentBlocked({-3, 0, 0}, {0, 0, 0}));
  EXPECT_FALSE(scene.SegmentBlocked({-3, 0, 0}, {-1.1, 0, 0}));
  EXPECT_FALSE(scene.SegmentBlocked({-3, 2, 0}, {3, 2, 0}));
}

TEST(Scene, BoundsCoverAllVertices) {
  const Scene scene = RoomScene();
  const auto b = scene.bounds_W();
  EXPECT_NEAR(b.min().x(), -6, 1e-6);
  EXPECT_NEAR(b.max().y(), 4, 1e-6);
  EXPECT_NEAR(b.max().z(), 3, 1e-6);
}

TEST(Scene, BadMeshesThrowNamingTheMesh) {
  Mesh bad_index = GroundQuad(0, 1, "quad_bad_index");
  bad_index.triangles[1][2] = 4;
  EXPECT_THAT([&] { Scene({bad_index}, {}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("quad_bad_index")));
  Mesh negative = GroundQuad(0, 1, "quad_negative");
  negative.triangles[0][0] = -1;
  EXPECT_THAT([&] { Scene({negative}, {}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("quad_negative")));
  Mesh nan = GroundQuad(0, 1, "quad_nan");
  nan.positions_W[2].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT([&] { Scene({nan}, {}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("quad_nan")));
  Mesh inf = GroundQuad(0, 1, "quad_inf");
  inf.positions_W[0].x() = std::numeric_limits<float>::infinity();
  EXPECT_THAT([&] { Scene({inf}, {}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("quad_inf")));
  Mesh empty;
  empty.name = "nothing_here";
  EXPECT_THAT([&] { Scene({GroundQuad(0, 1), empty}, {}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("nothing_here")));
  Mesh bad_material = GroundQuad(0, 1, "quad_material");
  bad_material.material = 3;
  EXPECT_THAT([&] { Scene({bad_material}, {Material{}}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("quad_material")));
}

TEST(Scene, MoveKeepsTheScene) {
  Scene a({GroundQuad(0, 10)}, {});
  Scene b(std::move(a));
  EXPECT_NEAR(b.Clearance({0, 0, 2}), 2.0, kClearanceTol_m);
  EXPECT_EQ(b.materials().size(), 1u);  // A default material is supplied.
  EXPECT_EQ(&b.material_of(0), &b.materials()[0]);
}

}  // namespace
}  // namespace wallflow::render
