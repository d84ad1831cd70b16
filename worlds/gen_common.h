#pragma once
/// \file
/// Internal helpers of the generated worlds: plane geometry on segments and
/// the construction of textured walls, boxes and height fields.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "worlds/gen_rng.h"
#include "worlds/gen_textures.h"
#include "worlds/world.h"

namespace wallflow::worlds::gen {

constexpr double kWallHeight_m = 3.0;
constexpr double kFlightHeight_m = 1.0;
/// The narrowest passage between surfaces that do not meet.
constexpr double kMinPassage_m = 2.5;

struct Seg {
  Eigen::Vector2d a, b;
};

double PointSegmentDistance(const Eigen::Vector2d& p, const Seg& s);
/// Distance between two segments (0 if they cross).
double SegmentDistance(const Seg& s, const Seg& t);
/// Even-odd point-in-polygon test.
bool InsidePolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& poly);
/// The smallest distance from p to any of the segments (+inf if none).
double Clearance(const Eigen::Vector2d& p, const std::vector<Seg>& segs);

/// A surface material drawn for `name`, appended to w.materials; its index.
int AddSurfaceMaterial(World& w, const GenSurface& s);

/// A vertical wall a -> b with its own drawn texture; with probability
/// p_textureless one textureless section of 1-4 m (at most half the wall).
void AddTexturedWall(World& w, GenRng& rng, const std::string& name, const Eigen::Vector2d& a,
                     const Eigen::Vector2d& b, double base_m, double height_m,
                     double p_textureless);

/// A square pillar (side 2 half_m, axis (c, s)) at centre, 3 m tall.
void AddPillar(World& w, GenRng& rng, const std::string& name, const Eigen::Vector2d& centre,
               double half_m, const Eigen::Vector2d& axis);

/// The four sides of that pillar as segments.
std::vector<Seg> PillarSegments(const Eigen::Vector2d& centre, double half_m,
                                const Eigen::Vector2d& axis);

/// A unit vector in a uniformly drawn direction (normalised rejection draw).
Eigen::Vector2d RandomDirection(GenRng& rng);

/// Start 1 m inside the wall a -> b (interior on its left), at its middle,
/// heading from b to a so the wall is on the vehicle's left.
/// The start beside the longest of `walls` (ties in their order) whose start pose keeps
/// at least 1 m from every segment of `obstacles`; false if none does.
bool StartBesideLongestClearWall(const std::vector<Seg>& walls, const std::vector<Seg>& obstacles,
                                 StartPose* start);

StartPose StartBesideWall(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double offset_m,
                          double z_m);

}  // namespace wallflow::worlds::gen
