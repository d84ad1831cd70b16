// Helpers of the generated worlds (gen_common.h).

#include "worlds/gen_common.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "worlds/primitives.h"

namespace wallflow::worlds::gen {

double PointSegmentDistance(const Eigen::Vector2d& p, const Seg& s) {
  const Eigen::Vector2d d = s.b - s.a;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((p - s.a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (s.a + t * d - p).norm();
}

namespace {
double Cross(const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
  return u.x() * v.y() - u.y() * v.x();
}
bool Cross(const Seg& s, const Seg& t) {
  const double d1 = Cross(s.b - s.a, t.a - s.a), d2 = Cross(s.b - s.a, t.b - s.a);
  const double d3 = Cross(t.b - t.a, s.a - t.a), d4 = Cross(t.b - t.a, s.b - t.a);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}
}  // namespace

double SegmentDistance(const Seg& s, const Seg& t) {
  if (Cross(s, t)) return 0.0;
  return std::min({PointSegmentDistance(s.a, t), PointSegmentDistance(s.b, t),
                   PointSegmentDistance(t.a, s), PointSegmentDistance(t.b, s)});
}

bool InsidePolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& poly) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

double Clearance(const Eigen::Vector2d& p, const std::vector<Seg>& segs) {
  double c = std::numeric_limits<double>::infinity();
  for (const Seg& s : segs) c = std::min(c, PointSegmentDistance(p, s));
  return c;
}

int AddSurfaceMaterial(World& w, const GenSurface& s) {
  w.materials.push_back(s.material);
  return static_cast<int>(w.materials.size()) - 1;
}

void AddTexturedWall(World& w, GenRng& rng, const std::string& name, const Eigen::Vector2d& a,
                     const Eigen::Vector2d& b, double base_m, double height_m,
                     double p_textureless) {
  const GenSurface surface = DrawSurface(w.name + "/" + name, rng);
  const int material = AddSurfaceMaterial(w, surface);
  const double length = (b - a).norm();
  std::vector<WallGap> gaps;
  int gap_material = -1;
  if (rng.Chance(p_textureless) && length >= 2.0) {
    const double len = rng.Uniform(1.0, std::min(4.0, 0.5 * length));
    const double begin = rng.Uniform(0.0, length - len);
    gaps.push_back({begin, begin + len});
    render::Material flat = TexturelessMaterial(w.name + "/" + name + "/textureless");
    flat.albedo_rgb = Eigen::Vector3f::Constant(static_cast<float>(rng.Uniform(0.2, 0.8)));
    w.materials.push_back(flat);
    gap_material = static_cast<int>(w.materials.size()) - 1;
  }
  const std::size_t first = w.meshes.size();
  AddWall(w.meshes, w.name + "/" + name, a, b, base_m, height_m, material, gaps, gap_material);
  for (std::size_t k = first; k < w.meshes.size(); ++k) {
    if (w.meshes[k].material == material) MapUvs(w.meshes[k], surface);
  }
}

std::vector<Seg> PillarSegments(const Eigen::Vector2d& centre, double half_m,
                                const Eigen::Vector2d& axis) {
  const Eigen::Vector2d u = half_m * axis, v(-u.y(), u.x());
  const Eigen::Vector2d c[4] = {centre + u + v, centre - u + v, centre - u - v, centre + u - v};
  return {{c[0], c[1]}, {c[1], c[2]}, {c[2], c[3]}, {c[3], c[0]}};
}

void AddPillar(World& w, GenRng& rng, const std::string& name, const Eigen::Vector2d& centre,
               double half_m, const Eigen::Vector2d& axis) {
  const GenSurface surface = DrawSurface(w.name + "/" + name, rng);
  const int material = AddSurfaceMaterial(w, surface);
  // Four walls rather than a box: each face its own panel, uvs in metres.
  const auto sides = PillarSegments(centre, half_m, axis);
  const std::size_t first = w.meshes.size();
  for (std::size_t i = 0; i < sides.size(); ++i) {
    AddWall(w.meshes, w.name + "/" + name + "/side" + std::to_string(i), sides[i].a, sides[i].b,
            0.0, kWallHeight_m, material);
  }
  for (std::size_t k = first; k < w.meshes.size(); ++k) MapUvs(w.meshes[k], surface);
}

Eigen::Vector2d RandomDirection(GenRng& rng) {
  for (int i = 0; i < 256; ++i) {
    const double x = rng.Uniform(-1.0, 1.0), y = rng.Uniform(-1.0, 1.0), r2 = x * x + y * y;
    if (r2 > 0.01 && r2 <= 1.0) return Eigen::Vector2d(x, y) / std::sqrt(r2);
  }
  return Eigen::Vector2d::UnitX();
}

bool StartBesideLongestClearWall(const std::vector<Seg>& walls, const std::vector<Seg>& obstacles,
                                 StartPose* start) {
  std::vector<std::size_t> order(walls.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) {
    return (walls[i].b - walls[i].a).squaredNorm() > (walls[j].b - walls[j].a).squaredNorm();
  });
  for (std::size_t i : order) {
    const StartPose s = StartBesideWall(walls[i].a, walls[i].b, 1.0, kFlightHeight_m);
    if (Clearance(s.p_WB.head<2>(), obstacles) >= 1.0 - 1e-9) {
      *start = s;
      return true;
    }
  }
  return false;
}

StartPose StartBesideWall(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double offset_m,
                          double z_m) {
  const Eigen::Vector2d t = (b - a).normalized(), n(-t.y(), t.x());  // n: into the interior
  const Eigen::Vector2d p = 0.5 * (a + b) + offset_m * n;
  StartPose s;
  s.p_WB = {p.x(), p.y(), z_m};
  s.yaw_rad = std::atan2(-t.y(), -t.x());
  return s;
}

}  // namespace wallflow::worlds::gen
