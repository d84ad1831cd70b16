// The 3D families: `basins` (a walled area with a rolling floor), `canyons`
// (a bending canyon of varying width) and `hills` (terrain with cliffs); see
// docs/worlds.md.

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "worlds/gen_common.h"
#include "worlds/gen_family.h"
#include "worlds/primitives.h"

namespace wallflow::worlds::gen {
namespace {

constexpr double kPiD = 3.14159265358979323846;

/// Smooth random relief: value noise on a lattice of spacing feature_m, hashed
/// from the integer lattice coordinates, blended with smoothstep; in [-0.5, 0.5).
class Relief {
 public:
  Relief(std::uint64_t seed, double feature_m) : seed_(seed), inv_(1.0 / feature_m) {}
  double operator()(double x, double y) const {
    const double fx = x * inv_, fy = y * inv_;
    const double ix = std::floor(fx), iy = std::floor(fy);
    const double wx = S(fx - ix), wy = S(fy - iy);
    const auto i = static_cast<std::int64_t>(ix), j = static_cast<std::int64_t>(iy);
    const double a = L(i, j), b = L(i + 1, j), c = L(i, j + 1), d = L(i + 1, j + 1);
    const double top = a + (b - a) * wx, bottom = c + (d - c) * wx;
    return top + (bottom - top) * wy;
  }

 private:
  static double S(double f) { return f * f * (3.0 - 2.0 * f); }
  double L(std::int64_t i, std::int64_t j) const {
    const std::uint64_t k =
        GenRng::Hash(seed_ ^ GenRng::Hash(static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL ^
                                          static_cast<std::uint64_t>(j)));
    return static_cast<double>(k >> 11) * 0x1.0p-53 - 0.5;
  }
  std::uint64_t seed_;
  double inv_;
};

/// Two or three octaves of relief with a total amplitude of about amplitude_m.
std::function<double(double, double)> DrawRelief(GenRng& rng, double amplitude_m,
                                                 double feature_m) {
  const int octaves = rng.Int(2, 3);
  std::vector<Relief> r;
  std::vector<double> amp;
  for (int k = 0; k < octaves; ++k) {
    r.emplace_back(rng.Next(), feature_m / (1 << k));
    amp.push_back(amplitude_m * rng.Uniform(0.6, 1.4) / (1 << k));
  }
  return [r, amp](double x, double y) {
    double z = 0.0;
    for (std::size_t k = 0; k < r.size(); ++k) z += amp[k] * r[k](x, y);
    return z;
  };
}

/// The floor as a height field over the box with its own drawn texture.
void AddGround(World& w, GenRng& rng, const Eigen::AlignedBox2d& box, double step_m,
               const std::function<double(double, double)>& height) {
  const GenSurface s = DrawSurface(w.name + "/ground", rng);
  const int m = AddSurfaceMaterial(w, s);
  w.meshes.push_back(MakeHeightField(w.name + "/ground", box.min().x(), box.max().x(),
                                     box.min().y(), box.max().y(), step_m, height, m));
  MapUvs(w.meshes.back(), s);
}

/// A wall along a polyline, cut into stretches of about stretch_m, each with
/// its own drawn texture (u continuous along the stretch).
void AddPolylineWall(World& w, GenRng& rng, const std::string& name,
                     const std::vector<Eigen::Vector2d>& pts, double base_m, double height_m,
                     double stretch_m) {
  std::size_t i = 0;
  int k = 0;
  while (i + 1 < pts.size()) {
    const GenSurface s = DrawSurface(w.name + "/" + name + std::to_string(k), rng);
    const int m = AddSurfaceMaterial(w, s);
    double u0 = 0.0;
    for (; i + 1 < pts.size() && u0 < stretch_m; ++i) {
      AddWall(w.meshes, w.name + "/" + name + std::to_string(k) + "/" + std::to_string(i), pts[i],
              pts[i + 1], base_m, height_m, m);
      for (auto& uv : w.meshes.back().uvs) uv.x() += static_cast<float>(u0);
      MapUvs(w.meshes.back(), s);
      u0 += (pts[i + 1] - pts[i]).norm();
    }
    ++k;
  }
}

}  // namespace

World Basins(std::uint32_t seed, const std::string& name) {
  GenRng rng(0x626173696EULL ^ (static_cast<std::uint64_t>(seed) << 20));
  World w;
  w.name = name;
  w.is_3d = true;
  // A star-shaped polygon of 5-8 corners, radius 20-35 m.
  const int n = rng.Int(5, 8);
  std::vector<Eigen::Vector2d> poly;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPiD * (i + rng.Uniform(0.1, 0.9)) / n, r = rng.Uniform(20.0, 35.0);
    poly.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  const auto floor = DrawRelief(rng, rng.Uniform(1.0, 4.0), rng.Uniform(10.0, 25.0));
  Eigen::AlignedBox2d box;
  for (const auto& p : poly) box.extend(p);
  box.extend(box.min() - Eigen::Vector2d(2, 2));
  box.extend(box.max() + Eigen::Vector2d(2, 2));
  AddGround(w, rng, box, 1.0, floor);
  const double wall_h = rng.Uniform(5.0, 10.0);
  for (int i = 0; i < n; ++i) {
    AddTexturedWall(w, rng, "wall" + std::to_string(i), poly[static_cast<std::size_t>(i)],
                    poly[static_cast<std::size_t>((i + 1) % n)], -6.0, 12.0 + wall_h, 0.25);
  }
  // Beside the longest wall, 1 m in and 1 m above the floor.
  int best = 0;
  for (int i = 1; i < n; ++i) {
    const auto len = [&](int k) {
      return (poly[static_cast<std::size_t>((k + 1) % n)] - poly[static_cast<std::size_t>(k)])
          .norm();
    };
    if (len(i) > len(best)) best = i;
  }
  w.start = StartBesideWall(poly[static_cast<std::size_t>(best)],
                            poly[static_cast<std::size_t>((best + 1) % n)], 1.0, 0.0);
  w.start.p_WB.z() = floor(w.start.p_WB.x(), w.start.p_WB.y()) + 1.0;
  return w;
}

World Canyons(std::uint32_t seed, const std::string& name) {
  GenRng rng(0x63616E796FULL ^ (static_cast<std::uint64_t>(seed) << 20));
  World w;
  w.name = name;
  w.is_3d = true;
  // Centreline in 2 m steps over 200 m; curvature a bounded random walk, the
  // heading kept within 100 deg of the start; half-width 2-5 m, smooth.
  constexpr double kStep = 2.0;
  const int steps = 100;
  std::vector<Eigen::Vector2d> c{{0.0, 0.0}}, left, right;
  std::vector<double> half{rng.Uniform(2.0, 5.0)}, heading{0.0};
  double kappa = 0.0, dh = 0.0;
  for (int i = 0; i < steps; ++i) {
    kappa = std::clamp(kappa + rng.Uniform(-0.01, 0.01), -0.06, 0.06);
    dh = std::clamp(dh + rng.Uniform(-0.15, 0.15), -0.3, 0.3);
    double h = heading.back() + kappa * kStep;
    if (std::abs(h) > 100.0 * kPiD / 180.0) kappa = -kappa, h = heading.back() + kappa * kStep;
    heading.push_back(h);
    half.push_back(std::clamp(half.back() + dh, 2.0, 5.0));
    c.push_back(c.back() + kStep * Eigen::Vector2d(std::cos(h), std::sin(h)));
  }
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector2d n(-std::sin(heading[i]), std::cos(heading[i]));
    left.push_back(c[i] + half[i] * n);
    right.push_back(c[i] - half[i] * n);
  }
  const auto floor = DrawRelief(rng, rng.Uniform(0.0, 1.5), rng.Uniform(10.0, 30.0));
  Eigen::AlignedBox2d box;
  for (std::size_t i = 0; i < c.size(); ++i) box.extend(left[i]), box.extend(right[i]);
  box.extend(box.min() - Eigen::Vector2d(2, 2));
  box.extend(box.max() + Eigen::Vector2d(2, 2));
  AddGround(w, rng, box, 1.0, floor);
  const double wall_h = rng.Uniform(8.0, 15.0);
  AddPolylineWall(w, rng, "left", left, -4.0, 4.0 + wall_h, 20.0);
  AddPolylineWall(w, rng, "right", right, -4.0, 4.0 + wall_h, 20.0);
  AddTexturedWall(w, rng, "start_cap", right.front(), left.front(), -4.0, 4.0 + wall_h, 0.0);
  AddTexturedWall(w, rng, "end_cap", left.back(), right.back(), -4.0, 4.0 + wall_h, 0.0);
  // 10 m in, 1 m from the left wall, along the centreline, 1 m above the floor.
  const std::size_t k = 5;
  const Eigen::Vector2d n(-std::sin(heading[k]), std::cos(heading[k]));
  const Eigen::Vector2d p = c[k] + (half[k] - 1.0) * n;
  w.start.p_WB = {p.x(), p.y(), floor(p.x(), p.y()) + 1.0};
  w.start.yaw_rad = heading[k];
  return w;
}

World Hills(std::uint32_t seed, const std::string& name) {
  GenRng rng(0x68696C6C73ULL ^ (static_cast<std::uint64_t>(seed) << 20));
  World w;
  w.name = name;
  w.is_3d = true;
  const auto base = DrawRelief(rng, rng.Uniform(3.0, 8.0), rng.Uniform(20.0, 40.0));
  // Cliffs: 1-2 steps of 2-6 m where another smooth field crosses a level,
  // rising over about 1 m horizontally.
  struct Cliff {
    Relief field;
    double level, height_m, sharpness;
  };
  std::vector<Cliff> cliffs;
  for (int k = rng.Int(1, 2); k > 0; --k) {
    const double feature = rng.Uniform(25.0, 50.0);
    // |grad field| ~ 1.5 / feature per metre: a transition of 1 m in field units.
    cliffs.push_back({Relief(rng.Next(), feature), rng.Uniform(-0.15, 0.15), rng.Uniform(2.0, 6.0),
                      feature / 1.5});
  }
  const auto height = [base, cliffs](double x, double y) {
    double z = base(x, y);
    for (const Cliff& c : cliffs) {
      const double t = std::clamp(0.5 + (c.field(x, y) - c.level) * c.sharpness, 0.0, 1.0);
      z += c.height_m * t * t * (3.0 - 2.0 * t);
    }
    return z;
  };
  AddGround(w, rng, Eigen::AlignedBox2d(Eigen::Vector2d(-80, -80), Eigen::Vector2d(80, 80)), 0.5,
            height);
  const double y0 = rng.Uniform(-30.0, 30.0);
  w.start.p_WB = {-70.0, y0, height(-70.0, y0) + 1.0};
  w.start.yaw_rad = 0.0;
  return w;
}

}  // namespace wallflow::worlds::gen
