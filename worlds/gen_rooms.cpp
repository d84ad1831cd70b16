// The `rooms` family: one random simple polygon per seed with acute, right and
// reflex corners, pillars and free-standing walls (docs/worlds.md).

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "worlds/gen_common.h"
#include "worlds/gen_family.h"

namespace wallflow::worlds::gen {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

enum class Corner { kAcute, kRight, kObtuse, kReflex };

/// Interior angles (degrees) summing to (n - 2) 180, with at least one acute
/// (30-80), one right (90) and one reflex (200-270) corner; obtuse corners
/// (100-170) and reflex ones absorb the remainder. Empty if that fails.
std::vector<double> DrawAngles(GenRng& rng, int n) {
  std::vector<Corner> cls(static_cast<std::size_t>(n));
  for (auto& c : cls) {
    const double u = rng.Uniform01();
    c = u < 0.15   ? Corner::kAcute
        : u < 0.45 ? Corner::kRight
        : u < 0.70 ? Corner::kReflex
                   : Corner::kObtuse;
  }
  // Three distinct positions get the required classes.
  const int i0 = rng.Int(0, n - 1), i1 = (i0 + rng.Int(1, n - 1)) % n;
  int i2 = rng.Int(0, n - 1);
  while (i2 == i0 || i2 == i1) i2 = (i2 + 1) % n;
  cls[static_cast<std::size_t>(i0)] = Corner::kAcute;
  cls[static_cast<std::size_t>(i1)] = Corner::kRight;
  cls[static_cast<std::size_t>(i2)] = Corner::kReflex;
  std::vector<double> a(cls.size()), lo(cls.size()), hi(cls.size());
  for (std::size_t i = 0; i < cls.size(); ++i) {
    switch (cls[i]) {
      case Corner::kAcute:
        lo[i] = hi[i] = a[i] = rng.Uniform(30.0, 80.0);
        break;
      case Corner::kRight:
        lo[i] = hi[i] = a[i] = 90.0;
        break;
      case Corner::kObtuse:
        lo[i] = 100.0, hi[i] = 170.0, a[i] = rng.Uniform(lo[i], hi[i]);
        break;
      case Corner::kReflex:
        lo[i] = 200.0, hi[i] = 270.0, a[i] = rng.Uniform(lo[i], hi[i]);
        break;
    }
  }
  double deficit = (n - 2) * 180.0;
  for (double x : a) deficit -= x;
  double room = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) room += deficit > 0 ? hi[i] - a[i] : a[i] - lo[i];
  if (room < std::abs(deficit)) return {};
  const double f = room > 0.0 ? std::abs(deficit) / room : 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    a[i] += deficit > 0 ? f * (hi[i] - a[i]) : -f * (a[i] - lo[i]);
  return a;
}

/// The polygon with those interior angles, anticlockwise, edges of drawn
/// lengths corrected (least change) to close. Empty if an edge ends up < 3 m or
/// two non-adjacent edges come closer than the passage width.
std::vector<Eigen::Vector2d> DrawPolygon(GenRng& rng, const std::vector<double>& angles_deg) {
  const int n = static_cast<int>(angles_deg.size());
  Eigen::MatrixXd A(2, n);
  Eigen::VectorXd l(n);
  double phi = rng.Uniform(0.0, 360.0);
  for (int i = 0; i < n; ++i) {
    if (i > 0) phi += 180.0 - angles_deg[static_cast<std::size_t>(i)];
    A(0, i) = std::cos(phi * kDeg);
    A(1, i) = std::sin(phi * kDeg);
    l[i] = rng.Uniform(4.0, 12.0);
  }
  const Eigen::Matrix2d M = A * A.transpose();
  l -= A.transpose() * M.ldlt().solve(A * l);
  if (l.minCoeff() < 3.0) return {};
  std::vector<Eigen::Vector2d> v(static_cast<std::size_t>(n));
  v[0] = Eigen::Vector2d::Zero();
  for (int i = 0; i + 1 < n; ++i)
    v[static_cast<std::size_t>(i + 1)] = v[static_cast<std::size_t>(i)] + l[i] * A.col(i);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through vertex 0
      const Seg si{v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>((i + 1) % n)]};
      const Seg sj{v[static_cast<std::size_t>(j)], v[static_cast<std::size_t>((j + 1) % n)]};
      if (SegmentDistance(si, sj) < kMinPassage_m + 0.05) return {};
    }
  }
  return v;
}

struct Obstacle {
  std::vector<Seg> segs;
  bool pillar = false;
  Eigen::Vector2d centre{0, 0}, axis{1, 0};
  double half_m = 0.0;
};

/// A pillar or free-standing wall inside the polygon, kMinPassage_m (+ margin)
/// from every wall and obstacle so far; nullopt after 300 failed draws.
std::optional<Obstacle> PlaceObstacle(GenRng& rng, bool pillar,
                                      const std::vector<Eigen::Vector2d>& poly,
                                      const std::vector<Seg>& taken) {
  Eigen::AlignedBox2d box;
  for (const auto& p : poly) box.extend(p);
  for (int k = 0; k < 300; ++k) {
    Obstacle o;
    o.pillar = pillar;
    o.centre = {rng.Uniform(box.min().x(), box.max().x()),
                rng.Uniform(box.min().y(), box.max().y())};
    o.axis = RandomDirection(rng);
    o.half_m = pillar ? rng.Uniform(0.2, 0.6) : rng.Uniform(1.0, 2.5);
    if (!InsidePolygon(o.centre, poly)) continue;
    o.segs = pillar
                 ? PillarSegments(o.centre, o.half_m, o.axis)
                 : std::vector<Seg>{{o.centre - o.half_m * o.axis, o.centre + o.half_m * o.axis}};
    bool ok = true;
    for (const Seg& s : o.segs) {
      for (const Seg& t : taken) ok = ok && SegmentDistance(s, t) >= kMinPassage_m + 0.1;
    }
    if (ok) return o;
  }
  return std::nullopt;
}

/// One room: polygon, obstacles, textures, start pose beside the longest wall
/// whose midpoint start lies 1 m from everything; nullopt if there is none.
std::optional<World> TryRoom(GenRng& rng, const std::string& name) {
  std::vector<Eigen::Vector2d> poly;
  for (int attempt = 0; attempt < 10000 && poly.empty(); ++attempt) {
    const auto angles = DrawAngles(rng, rng.Int(6, 14));
    if (!angles.empty()) poly = DrawPolygon(rng, angles);
  }
  if (poly.empty()) throw std::runtime_error(name + ": no polygon found (generator bug)");
  World w;
  w.name = name;
  std::vector<Seg> walls;
  for (std::size_t i = 0; i < poly.size(); ++i)
    walls.push_back({poly[i], poly[(i + 1) % poly.size()]});
  std::vector<Seg> taken = walls;
  std::vector<Obstacle> obstacles;
  const int n_pillars = rng.Int(0, 2), n_free = rng.Int(n_pillars == 0 ? 1 : 0, 2);
  for (int k = 0; k < n_pillars + n_free; ++k) {
    if (auto o = PlaceObstacle(rng, k < n_pillars, poly, taken)) {
      taken.insert(taken.end(), o->segs.begin(), o->segs.end());
      obstacles.push_back(*o);
    }
  }
  for (std::size_t i = 0; i < walls.size(); ++i) {
    AddTexturedWall(w, rng, "wall" + std::to_string(i), walls[i].a, walls[i].b, 0.0, kWallHeight_m,
                    0.3);
  }
  int n_p = 0, n_f = 0;
  for (const Obstacle& o : obstacles) {
    if (o.pillar) {
      AddPillar(w, rng, "pillar" + std::to_string(n_p++), o.centre, o.half_m, o.axis);
    } else {
      AddTexturedWall(w, rng, "freewall" + std::to_string(n_f++), o.segs[0].a, o.segs[0].b, 0.0,
                      kWallHeight_m, 0.3);
    }
  }
  if (StartBesideLongestClearWall(walls, taken, &w.start)) return w;
  return std::nullopt;
}

}  // namespace

World Rooms(std::uint32_t seed, const std::string& name) {
  GenRng rng(0x726F6F6D73ULL ^ (static_cast<std::uint64_t>(seed) << 20));
  for (int attempt = 0; attempt < 100; ++attempt) {
    if (auto w = TryRoom(rng, name)) return *w;
  }
  throw std::runtime_error(name + ": no room with a start pose found (generator bug)");
}

}  // namespace wallflow::worlds::gen
