// The built-in worlds, generated in code (no files needed for `wallflow sim`).
// Documented, with their start poses, in docs/worlds.md.

#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/frames.h"
#include "worlds/primitives.h"
#include "worlds/world.h"

namespace wallflow::worlds {
namespace {

constexpr double kWallHeight_m = 3.0;
/// Coarsest procedural feature on walls and ground: a few pixels at 10 m in a
/// 512-wide panorama, so flow stays measurable across the rooms.
constexpr double kWallFeature_m = 0.5;
constexpr double kGroundFeature_m = 1.0;
/// Height of the 2D vehicle's start (the ring of rays), metres.
constexpr double kFlightHeight_m = 1.0;

/// A closed or open chain of vertical walls through `corners` (anticlockwise for
/// a room), each with its own procedural material (seed = seed0 + index), and
/// optional textureless sections per wall.
void AddWallChain(World& w, const std::vector<Eigen::Vector2d>& corners, bool closed,
                  std::uint32_t seed0, const std::map<int, std::vector<WallGap>>& gaps = {}) {
  const std::size_t n = closed ? corners.size() : corners.size() - 1;
  int gap_material = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string name = w.name + "/wall" + std::to_string(i);
    w.materials.push_back(
        ProceduralMaterial(name, seed0 + static_cast<std::uint32_t>(i), kWallFeature_m));
    const int material = static_cast<int>(w.materials.size()) - 1;
    std::vector<WallGap> g;
    if (auto it = gaps.find(static_cast<int>(i)); it != gaps.end()) {
      g = it->second;
      if (gap_material < 0) {
        w.materials.push_back(TexturelessMaterial(w.name + "/textureless"));
        gap_material = static_cast<int>(w.materials.size()) - 1;
      }
    }
    AddWall(w.meshes, name, corners[i], corners[(i + 1) % corners.size()], 0.0, kWallHeight_m,
            material, g, gap_material);
  }
}

World Corridor() {
  World w;
  w.name = "corridor";
  // 60 m long, 2.5 m wide, closed at both ends.
  AddWallChain(w, {{0.0, -1.25}, {60.0, -1.25}, {60.0, 1.25}, {0.0, 1.25}}, true, 100);
  w.start.p_WB = {5.0, 0.25, kFlightHeight_m};  // 1 m from the left wall (y = +1.25)
  w.start.yaw_rad = 0.0;
  return w;
}

World CornerRoom() {
  World w;
  w.name = "corner_room";
  // Anticlockwise: an acute inside corner at (-6, 9) (56.3 deg), a reflex
  // (convex) corner at (5, 4) (270 deg inside), right angles elsewhere except
  // (0, 0) (123.7 deg). 16 m x 9 m overall, 92 m^2.
  AddWallChain(w, {{0, 0}, {10, 0}, {10, 4}, {5, 4}, {5, 9}, {-6, 9}}, true, 200);
  // 1 m from the south wall (y = 0), heading west: the wall is on the left.
  w.start.p_WB = {6.0, 1.0, kFlightHeight_m};
  w.start.yaw_rad = kPi;
  return w;
}

World Gaps() {
  World w;
  w.name = "gaps";
  // A 16 m x 10 m room; each wall has one textureless section: 31 %, 30 %,
  // 39 % and 20 % of its length.
  AddWallChain(w, {{0, 0}, {16, 0}, {16, 10}, {0, 10}}, true, 300,
               {{0, {{5.0, 10.0}}}, {1, {{3.0, 6.0}}}, {2, {{4.0, 10.2}}}, {3, {{2.0, 4.0}}}});
  // 1 m from the south wall, heading west, textured wall on the left; its
  // textureless stretch x in [5, 10] begins 4 m ahead.
  w.start.p_WB = {14.0, 1.0, kFlightHeight_m};
  w.start.yaw_rad = kPi;
  return w;
}

World LongWall() {
  World w;
  w.name = "long_wall";
  AddWallChain(w, {{-100.0, 0.0}, {100.0, 0.0}}, false, 400);
  w.start.p_WB = {-50.0, -1.0, kFlightHeight_m};  // wall 1 m on the left, 150 m ahead
  w.start.yaw_rad = 0.0;
  return w;
}

/// Rolling terrain height, metres: a fixed sum of sinusoids (deterministic, no
/// RNG); amplitude about +-2.5 m, slopes below about 0.75.
double TerrainHeight(double x, double y) {
  return 1.5 * std::sin(kTwoPi * x / 47.0 + 0.3) * std::cos(kTwoPi * y / 61.0 + 1.1) +
         0.8 * std::sin(kTwoPi * (x + y) / 23.0 + 2.0) +
         0.2 * std::cos(kTwoPi * (x - 2.0 * y) / 13.0 + 0.7);
}

World Terrain() {
  World w;
  w.name = "terrain";
  w.is_3d = true;
  w.materials.push_back(ProceduralMaterial("terrain/ground", 500, kGroundFeature_m));
  w.meshes.push_back(
      MakeHeightField("terrain/ground", -100.0, 100.0, -100.0, 100.0, 1.0, TerrainHeight, 0));
  w.start.p_WB = {-80.0, 0.0, TerrainHeight(-80.0, 0.0) + 1.0};
  w.start.yaw_rad = 0.0;
  return w;
}

World Canyon() {
  World w;
  w.name = "canyon";
  w.is_3d = true;
  // 200 m long along x, 6 m wide, walls 8 m high, flat floor.
  constexpr double kHalfWidth_m = 3.0, kLength_m = 200.0, kCanyonWall_m = 8.0;
  for (int side = 0; side < 2; ++side) {
    const double y = side == 0 ? kHalfWidth_m : -kHalfWidth_m;
    const std::string name = std::string("canyon/") + (side == 0 ? "left_wall" : "right_wall");
    w.materials.push_back(
        ProceduralMaterial(name, 600 + static_cast<std::uint32_t>(side), kWallFeature_m));
    AddWall(w.meshes, name, {-0.5 * kLength_m, y}, {0.5 * kLength_m, y}, 0.0, kCanyonWall_m,
            static_cast<int>(w.materials.size()) - 1);
  }
  w.materials.push_back(ProceduralMaterial("canyon/floor", 602, kGroundFeature_m));
  w.meshes.push_back(MakeQuad("canyon/floor", kLength_m, 2.0 * kHalfWidth_m,
                              Eigen::Isometry3d::Identity(),
                              static_cast<int>(w.materials.size()) - 1, 5.0));
  w.start.p_WB = {-90.0, kHalfWidth_m - 1.0, 1.0};  // 1 m from the left wall, 1 m up
  w.start.yaw_rad = 0.0;
  return w;
}

World Plane() {
  World w;
  w.name = "plane";
  w.is_3d = true;
  w.materials.push_back(ProceduralMaterial("plane/ground", 700, kGroundFeature_m));
  w.meshes.push_back(
      MakeQuad("plane/ground", 1000.0, 1000.0, Eigen::Isometry3d::Identity(), 0, 20.0));
  w.start.p_WB = {0.0, 0.0, 1.0};
  w.start.yaw_rad = 0.0;
  return w;
}

const std::vector<std::pair<std::string, std::function<World()>>>& Registry() {
  static const std::vector<std::pair<std::string, std::function<World()>>> registry = {
      {"corner_room", CornerRoom}, {"corridor", Corridor}, {"gaps", Gaps},
      {"long_wall", LongWall},     {"terrain", Terrain},   {"canyon", Canyon},
      {"plane", Plane}};
  return registry;
}

}  // namespace

std::vector<std::string> BuiltinWorldNames() {
  std::vector<std::string> names;
  for (const auto& [name, make] : Registry()) names.push_back(name);
  return names;
}

World MakeBuiltinWorld(const std::string& name) {
  for (const auto& [known, make] : Registry()) {
    if (known == name) return make();
  }
  std::string list;
  for (const auto& [known, make] : Registry()) list += (list.empty() ? "" : ", ") + known;
  throw std::invalid_argument("unknown built-in world '" + name + "' (known: " + list + ")");
}

}  // namespace wallflow::worlds
