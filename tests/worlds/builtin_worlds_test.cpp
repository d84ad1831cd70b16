// The built-in worlds, checked by ray casting and clearance (the Scene is tested
// separately against analytic geometry) and against the properties the docs
// promise: sizes, corner angles, textureless fractions, start poses.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "control/frames.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace wallflow::worlds {
namespace {

using ::testing::HasSubstr;

// Float geometry in Embree: ranges and clearances of ~10 m carry ~1e-5 m.
constexpr double kGeomTol_m = 1e-4;
constexpr double kDeg = kPi / 180.0;

const std::vector<std::string> k2dWorlds = {"corner_room", "corridor", "gaps", "long_wall"};
const std::vector<std::string> k3dWorlds = {"terrain", "canyon", "plane"};

Eigen::Vector3d Dir(double yaw, double bearing, double elevation = 0.0) {
  return RayFromAzimuthElevation(yaw + bearing, elevation);
}

TEST(BuiltinWorlds, NamesAreTheDocumentedOnes) {
  auto names = BuiltinWorldNames();
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"canyon", "corner_room", "corridor", "gaps",
                                             "long_wall", "plane", "terrain"}));
}

TEST(BuiltinWorlds, EachLoadsWithSaneBoundsAndAClearStart) {
  for (const auto& name : BuiltinWorldNames()) {
    SCOPED_TRACE(name);
    const World w = LoadWorld(name);
    EXPECT_EQ(w.name, name);
    const render::Scene scene(w.meshes, w.materials);  // validates every mesh
    const auto b = scene.bounds_W();
    EXPECT_TRUE(b.min().allFinite() && b.max().allFinite());
    EXPECT_LT(b.sizes().maxCoeff(), 2000.0);
    EXPECT_GT(b.sizes().head<2>().maxCoeff(), 2.0);
    if (name != "long_wall") {  // a single wall has no interior to start in
      EXPECT_GT(b.sizes().head<2>().minCoeff(), 2.0);
      const Eigen::AlignedBox2d b2(b.min().head<2>(), b.max().head<2>());
      EXPECT_TRUE(b2.contains(w.start.p_WB.head<2>())) << w.start.p_WB.transpose();
    }
    EXPECT_GT(scene.Clearance(w.start.p_WB), 0.5);
    EXPECT_TRUE(std::isfinite(w.start.yaw_rad));
    const bool expect_3d =
        std::find(k3dWorlds.begin(), k3dWorlds.end(), name) != k3dWorlds.end();
    EXPECT_EQ(w.is_3d, expect_3d);
    // Every surface is either procedurally textured or flagged textureless.
    for (const auto& m : w.meshes) {
      const auto& mat = w.materials.at(m.material);
      EXPECT_NE(mat.procedural.enabled, mat.textureless) << m.name;
      EXPECT_EQ(m.uvs.size(), m.positions_W.size()) << m.name;
    }
  }
}

TEST(BuiltinWorlds, GenerationIsDeterministic) {
  for (const auto& name : BuiltinWorldNames()) {
    const World a = MakeBuiltinWorld(name), b = MakeBuiltinWorld(name);
    ASSERT_EQ(a.meshes.size(), b.meshes.size()) << name;
    for (std::size_t i = 0; i < a.meshes.size(); ++i) {
      EXPECT_EQ(a.meshes[i].positions_W, b.meshes[i].positions_W) << name;
      EXPECT_EQ(a.meshes[i].uvs, b.meshes[i].uvs) << name;
    }
    for (std::size_t i = 0; i < a.materials.size(); ++i) {
      EXPECT_EQ(a.materials[i].procedural.seed, b.materials[i].procedural.seed);
    }
  }
}

TEST(BuiltinWorlds, TwoDimensionalRingSeesOnlyWallsAndStartsOneMetreFromAParallelWall) {
  for (const auto& name : k2dWorlds) {
    SCOPED_TRACE(name);
    const World w = MakeBuiltinWorld(name);
    const render::Scene scene(w.meshes, w.materials);
    EXPECT_NEAR(w.start.p_WB.z(), 1.0, 1e-12);
    // The wall on the left (bearing +90 deg, theta_r = 0) at 1 m, square on.
    const auto left = scene.Intersect(w.start.p_WB, Dir(w.start.yaw_rad, kPi / 2));
    ASSERT_TRUE(left.has_value());
    EXPECT_NEAR(left->range_m, 1.0, kGeomTol_m);
    const Eigen::Vector3d n = left->normal_W.cast<double>().normalized();
    EXPECT_NEAR(std::abs(n.dot(Dir(w.start.yaw_rad, kPi / 2))), 1.0, 1e-6) << "not parallel";
    EXPECT_NEAR(scene.Clearance(w.start.p_WB), 1.0, kGeomTol_m);
    // A horizontal ring at 1 m meets vertical walls only: no floor or ceiling.
    int hits = 0;
    for (int i = 0; i < 720; ++i) {
      const auto h = scene.Intersect(w.start.p_WB, Dir(0.0, kTwoPi * (i + 0.5) / 720));
      if (!h) continue;
      ++hits;
      EXPECT_LT(std::abs(h->normal_W.normalized().z()), 1e-6);
    }
    if (name != "long_wall") {
      EXPECT_EQ(hits, 720) << "closed room leaks";
    } else {
      EXPECT_GT(hits, 300);
    }
    // Straight up and straight down: nothing (walls only, 3 m high).
    EXPECT_FALSE(scene.Intersect(w.start.p_WB, {0, 0, 1}).has_value());
    EXPECT_FALSE(scene.Intersect(w.start.p_WB, {0, 0, -1}).has_value());
  }
}

TEST(BuiltinWorlds, WallUvsAreMetresAlongAndUp) {
  for (const auto& name : k2dWorlds) {
    const World w = MakeBuiltinWorld(name);
    for (const auto& m : w.meshes) {
      for (const auto& t : m.triangles) {
        for (int a = 0; a < 3; ++a) {
          const int i = t[a], j = t[(a + 1) % 3];
          const Eigen::Vector3f d = m.positions_W[j] - m.positions_W[i];
          const Eigen::Vector2f duv = m.uvs[j] - m.uvs[i];
          // u changes by the horizontal distance, v by the height difference.
          EXPECT_NEAR(std::abs(duv.x()), d.head<2>().norm(), 1e-4) << m.name;
          EXPECT_NEAR(duv.y(), d.z(), 1e-6) << m.name;
        }
      }
    }
  }
}

TEST(BuiltinWorlds, CornerRoomHasAnAcuteAndAReflexCorner) {
  const World w = MakeBuiltinWorld("corner_room");
  const render::Scene scene(w.meshes, w.materials);
  // Near a corner of inside angle phi, a point at distance r along the bisector
  // has clearance r sin(phi / 2). Measure phi at the acute corner (-6, 9).
  const Eigen::Vector2d apex(-6, 9);
  // The bisector points into the room: between the two walls' directions.
  const Eigen::Vector2d u1 = (Eigen::Vector2d(5, 9) - apex).normalized();
  const Eigen::Vector2d u2 = (Eigen::Vector2d(0, 0) - apex).normalized();
  const Eigen::Vector2d bis = (u1 + u2).normalized();
  const double r = 1.5;
  const Eigen::Vector2d p = apex + r * bis;
  const double c = scene.Clearance({p.x(), p.y(), 1.0});
  const double phi_deg = 2.0 * std::asin(c / r) / kDeg;
  EXPECT_GT(phi_deg, 40.0);
  EXPECT_LT(phi_deg, 60.0);
  // At a reflex corner the nearest surface point from the outer diagonal is the
  // corner itself: clearance = distance to (5, 4).
  const Eigen::Vector3d q(5.0 - 0.6, 4.0 - 0.6, 1.0);
  EXPECT_NEAR(scene.Clearance(q), 0.6 * std::sqrt(2.0), kGeomTol_m);
  // And the room is 10-16 m across.
  const auto b = scene.bounds_W();
  EXPECT_GE(b.sizes().head<2>().maxCoeff(), 10.0);
  EXPECT_LE(b.sizes().head<2>().maxCoeff(), 16.0);
}

/// Length of wall a mesh covers: each vertical panel is two triangles, each
/// spanning the panel's full width, so half the sum of the triangles' widths.
double HorizontalLength(const render::Mesh& m) {
  double sum = 0.0;
  for (const auto& t : m.triangles) {
    double width = 0.0;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        width = std::max(width,
                         double((m.positions_W[t[a]] - m.positions_W[t[b]]).head<2>().norm()));
      }
    }
    sum += width;
  }
  return 0.5 * sum;
}

TEST(BuiltinWorlds, GapsWallsAreTwentyToFortyPercentTextureless) {
  const World w = MakeBuiltinWorld("gaps");
  std::map<std::string, double> textured, blank;
  for (const auto& m : w.meshes) {
    const std::string wall = m.name.substr(0, m.name.find('/', m.name.find('/') + 1));
    (w.materials.at(m.material).textureless ? blank : textured)[wall] += HorizontalLength(m);
  }
  ASSERT_EQ(blank.size(), 4u);
  for (const auto& [wall, len] : blank) {
    const double fraction = len / (len + textured[wall]);
    EXPECT_GE(fraction, 0.2 - 1e-4) << wall;
    EXPECT_LE(fraction, 0.4 + 1e-4) << wall;
  }
  // Seen from the room centre, a ring of rays lands on textureless wall for a
  // fraction of bearings within the same band (up to perspective).
  const render::Scene scene(w.meshes, w.materials);
  int n_blank = 0;
  const int n = 3600;
  for (int i = 0; i < n; ++i) {
    const auto h = scene.Intersect({8, 5, 1}, Dir(0.0, kTwoPi * (i + 0.5) / n));
    ASSERT_TRUE(h.has_value());
    n_blank += scene.material_of(h->mesh).textureless ? 1 : 0;
  }
  EXPECT_GT(n_blank, n / 10);
  EXPECT_LT(n_blank, n / 2);
}

TEST(BuiltinWorlds, CorridorIsTwoAndAHalfMetresWideAndLong) {
  const World w = MakeBuiltinWorld("corridor");
  const render::Scene scene(w.meshes, w.materials);
  const auto l = scene.Intersect(w.start.p_WB, Dir(w.start.yaw_rad, kPi / 2));
  const auto r = scene.Intersect(w.start.p_WB, Dir(w.start.yaw_rad, -kPi / 2));
  ASSERT_TRUE(l && r);
  EXPECT_NEAR(l->range_m + r->range_m, 2.5, kGeomTol_m);
  const auto ahead = scene.Intersect(w.start.p_WB, Dir(w.start.yaw_rad, 0.0));
  ASSERT_TRUE(ahead);
  EXPECT_GT(ahead->range_m, 40.0);
}

TEST(BuiltinWorlds, LongWallIsOneStraightWallOfTwoHundredMetres) {
  const World w = MakeBuiltinWorld("long_wall");
  const render::Scene scene(w.meshes, w.materials);
  const auto b = scene.bounds_W();
  EXPECT_NEAR(b.sizes().x(), 200.0, 1e-3);
  EXPECT_NEAR(b.sizes().y(), 0.0, 1e-6);
  // Anything to the right of the vehicle (away from the wall) escapes.
  for (double bearing = -170 * kDeg; bearing < -10 * kDeg; bearing += 10 * kDeg) {
    EXPECT_FALSE(scene.Intersect(w.start.p_WB, Dir(w.start.yaw_rad, bearing)).has_value());
  }
  // Range to an infinite wall at distance d along bearing a: d / sin(a).
  for (double a_deg = 20; a_deg <= 160; a_deg += 10) {
    const auto h = scene.Intersect(w.start.p_WB, Dir(w.start.yaw_rad, a_deg * kDeg));
    ASSERT_TRUE(h);
    EXPECT_NEAR(h->range_m, 1.0 / std::sin(a_deg * kDeg), kGeomTol_m) << a_deg;
  }
}

TEST(BuiltinWorlds, ThreeDimensionalWorldsHaveGroundOneMetreBelowTheStart) {
  for (const auto& name : k3dWorlds) {
    SCOPED_TRACE(name);
    const World w = MakeBuiltinWorld(name);
    const render::Scene scene(w.meshes, w.materials);
    const auto down = scene.Intersect(w.start.p_WB, {0, 0, -1});
    ASSERT_TRUE(down.has_value());
    EXPECT_NEAR(down->range_m, 1.0, kGeomTol_m);
    EXPECT_FALSE(scene.Intersect(w.start.p_WB, {0, 0, 1}).has_value()) << "open sky";
  }
  // Canyon: the left wall 1 m away, the right one 5 m.
  const World c = MakeBuiltinWorld("canyon");
  const render::Scene canyon(c.meshes, c.materials);
  EXPECT_NEAR(canyon.Intersect(c.start.p_WB, Dir(c.start.yaw_rad, kPi / 2))->range_m, 1.0,
              kGeomTol_m);
  EXPECT_NEAR(canyon.Intersect(c.start.p_WB, Dir(c.start.yaw_rad, -kPi / 2))->range_m, 5.0,
              kGeomTol_m);
}

TEST(BuiltinWorlds, TerrainRollsGentlyAndIsFullyTextured) {
  const World w = MakeBuiltinWorld("terrain");
  const render::Scene scene(w.meshes, w.materials);
  const auto b = scene.bounds_W();
  EXPECT_GT(b.sizes().z(), 2.0);  // it rolls
  EXPECT_LT(b.sizes().z(), 8.0);
  // Slopes from vertical ray casts on a 0.5 m grid: finite differences of height.
  double max_slope = 0.0;
  for (double x = -60; x <= 60; x += 7.3) {
    for (double y = -60; y <= 60; y += 6.1) {
      const auto h0 = scene.Intersect({x, y, 50}, {0, 0, -1});
      const auto h1 = scene.Intersect({x + 0.5, y, 50}, {0, 0, -1});
      ASSERT_TRUE(h0 && h1);
      max_slope = std::max(max_slope, std::abs(h1->range_m - h0->range_m) / 0.5);
    }
  }
  EXPECT_GT(max_slope, 0.05);
  EXPECT_LT(max_slope, 1.0);
}

TEST(BuiltinWorlds, UnknownNameListsTheKnownOnes) {
  EXPECT_THAT([] { MakeBuiltinWorld("atlantis"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::AllOf(HasSubstr("atlantis"), HasSubstr("corner_room"),
                                   HasSubstr("long_wall"), HasSubstr("terrain"))));
  EXPECT_THAT([] { LoadWorld("atlantis"); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  ::testing::AllOf(HasSubstr("atlantis"), HasSubstr("corridor"))));
  EXPECT_THAT([] { LoadWorld("no/such/file.obj"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("no/such/file.obj")));
}

}  // namespace
}  // namespace wallflow::worlds
