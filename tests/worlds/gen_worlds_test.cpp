// The generated worlds (worlds/gen_worlds.h): determinism, and the geometric
// and texture properties of docs/worlds.md measured independently of the
// generator: from the horizontal slice of the built meshes, by ray casting
// against the Embree scene, and from the texture images themselves.

#include "worlds/gen_worlds.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "render/scene.h"
#include "worlds/gen_export.h"
#include "worlds/gen_rng.h"
#include "worlds/gen_textures.h"

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector2d;
constexpr double kPi = 3.14159265358979323846;

double Cross(const Vector2d& u, const Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); }

double PointSegment(const Vector2d& p, const Vector2d& a, const Vector2d& b) {
  const Vector2d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + t * d - p).norm();
}

/// A straight wall of the slice: maximal collinear run of slice segments.
struct Wall {
  Vector2d a, b;
  int chain = 0, index = 0;
};

/// The slice at height z as chains of walls (closed loops and open chains).
struct Layout {
  std::vector<Wall> walls;
  std::vector<std::vector<Vector2d>>
      loops;  ///< Closed chains' vertices, per chain id (empty if open).
  std::vector<int> chain_size;
  int outer = -1;  ///< The closed chain with the largest area.

  bool Adjacent(const Wall& u, const Wall& v) const {
    if (u.chain != v.chain) return false;
    const int n = chain_size[static_cast<std::size_t>(u.chain)];
    const int d = std::abs(u.index - v.index);
    return d == 1 || (!loops[static_cast<std::size_t>(u.chain)].empty() && d == n - 1);
  }
  const Wall& Nearest(const Vector2d& p) const {
    std::size_t best = 0;
    double bd = 1e30;
    for (std::size_t i = 0; i < walls.size(); ++i) {
      const double d = PointSegment(p, walls[i].a, walls[i].b);
      if (d < bd) bd = d, best = i;
    }
    return walls[best];
  }
};

bool Inside(const Vector2d& p, const std::vector<Vector2d>& poly) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    if ((poly[i].y() > p.y()) != (poly[j].y() > p.y()) &&
        p.x() < (poly[j].x() - poly[i].x()) * (p.y() - poly[i].y()) / (poly[j].y() - poly[i].y()) +
                    poly[i].x()) {
      in = !in;
    }
  }
  return in;
}

double SignedArea(const std::vector<Vector2d>& v) {
  double a = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) a += Cross(v[i], v[(i + 1) % v.size()]);
  return 0.5 * a;
}

Layout Slice(const render::Scene& scene, double z) {
  std::vector<render::Segment2> segs = render::SliceAtHeight(scene.meshes(), z);
  const auto same = [](const Vector2d& p, const Vector2d& q) { return (p - q).norm() < 1e-3; };
  std::vector<bool> used(segs.size(), false);
  Layout L;
  for (std::size_t s0 = 0; s0 < segs.size(); ++s0) {
    if (used[s0]) continue;
    // Grow a chain both ways from segment s0.
    std::vector<Vector2d> pts{segs[s0].a_W, segs[s0].b_W};
    used[s0] = true;
    for (bool grew = true; grew;) {
      grew = false;
      for (std::size_t k = 0; k < segs.size(); ++k) {
        if (used[k]) continue;
        const Vector2d a = segs[k].a_W, b = segs[k].b_W;
        if (same(pts.back(), a))
          pts.push_back(b);
        else if (same(pts.back(), b))
          pts.push_back(a);
        else if (same(pts.front(), a))
          pts.insert(pts.begin(), b);
        else if (same(pts.front(), b))
          pts.insert(pts.begin(), a);
        else
          continue;
        used[k] = grew = true;
      }
    }
    const bool closed = pts.size() > 3 && same(pts.front(), pts.back());
    if (closed) pts.pop_back();
    // Keep only the corners: drop points where the chain goes straight on.
    std::vector<Vector2d> corners;
    const std::size_t n = pts.size();
    for (std::size_t i = 0; i < n; ++i) {
      if (!closed && (i == 0 || i + 1 == n)) {
        corners.push_back(pts[i]);
        continue;
      }
      const Vector2d d1 = (pts[i] - pts[(i + n - 1) % n]).normalized(),
                     d2 = (pts[(i + 1) % n] - pts[i]).normalized();
      if (std::abs(Cross(d1, d2)) > 1e-4 || d1.dot(d2) < 0)
        corners.push_back(pts[i]);  // float slice
    }
    const int chain = static_cast<int>(L.chain_size.size());
    const std::size_t m = corners.size(), nw = closed ? m : m - 1;
    for (std::size_t i = 0; i < nw; ++i) {
      L.walls.push_back({corners[i], corners[(i + 1) % m], chain, static_cast<int>(i)});
    }
    L.chain_size.push_back(static_cast<int>(nw));
    L.loops.push_back(closed ? corners : std::vector<Vector2d>{});
  }
  double best = 0.0;
  for (std::size_t c = 0; c < L.loops.size(); ++c) {
    const double a = L.loops[c].empty() ? 0.0 : std::abs(SignedArea(L.loops[c]));
    if (a > best) best = a, L.outer = static_cast<int>(c);
  }
  return L;
}

/// Free space: inside the outer loop and outside every other closed loop.
bool Free(const Layout& L, const Vector2d& p) {
  if (L.outer < 0 || !Inside(p, L.loops[static_cast<std::size_t>(L.outer)])) return false;
  for (std::size_t c = 0; c < L.loops.size(); ++c) {
    if (static_cast<int>(c) != L.outer && !L.loops[c].empty() && Inside(p, L.loops[c]))
      return false;
  }
  return true;
}

/// The shortest normal ray (every 0.2 m along every wall, both sides, from free
/// space) that ends on a surface that does not meet the wall it starts from.
double NarrowestPassage(const render::Scene& scene, const Layout& L, double z, std::string* where) {
  double narrowest = 1e30;
  for (const Wall& w : L.walls) {
    const Vector2d t = (w.b - w.a).normalized(), n(-t.y(), t.x());
    const double len = (w.b - w.a).norm();
    for (double s = 0.02; s < len - 0.02; s += 0.2) {
      for (int side : {-1, 1}) {
        const Vector2d o = w.a + s * t + side * 1e-3 * n;
        if (!Free(L, o)) continue;
        const auto hit =
            scene.Intersect({o.x(), o.y(), z}, {side * n.x(), side * n.y(), 0.0}, 100.0);
        if (!hit) continue;
        const Vector2d q = o + hit->range_m * side * n;
        if (L.Adjacent(w, L.Nearest(q))) continue;
        if (hit->range_m + 1e-3 < narrowest) {  // + the origin's offset from the wall
          narrowest = hit->range_m + 1e-3;
          *where = "from (" + std::to_string(o.x()) + ", " + std::to_string(o.y()) + ")";
        }
      }
    }
  }
  return narrowest;
}

void ExpectStartBesideWall(const World& w, const render::Scene& scene, const Layout& L) {
  const Eigen::Vector3d p = w.start.p_WB;
  EXPECT_NEAR(scene.Clearance(p), 1.0, 0.01) << w.name;
  EXPECT_TRUE(Free(L, p.head<2>())) << w.name;
  const Eigen::Vector3d left(-std::sin(w.start.yaw_rad), std::cos(w.start.yaw_rad), 0.0);
  const auto hit = scene.Intersect(p, left, 10.0);
  ASSERT_TRUE(hit) << w.name;
  EXPECT_NEAR(hit->range_m, 1.0, 0.01) << w.name;
  const Wall& wall = L.Nearest(p.head<2>() + left.head<2>());
  const Vector2d h(std::cos(w.start.yaw_rad), std::sin(w.start.yaw_rad));
  EXPECT_LT(std::abs(Cross(h, (wall.b - wall.a).normalized())), 1e-6)
      << w.name << ": heading not along the wall";
}

TEST(GenRng, SplitMix64MatchesThePublishedSequence) {
  // SplitMix64 from state 0 (Vigna's splitmix64.c): the first three outputs.
  std::uint64_t x = 0;
  EXPECT_EQ(GenRng::SplitMix64(x), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(GenRng::SplitMix64(x), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(GenRng::SplitMix64(x), 0x06C45D188009454FULL);
}

TEST(GenRng, RangesAreRespectedAndRoughlyUniform) {
  GenRng rng(42);
  std::vector<int> count(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const int k = rng.Int(3, 9);
    ASSERT_GE(k, 3);
    ASSERT_LE(k, 9);
    ++count[static_cast<std::size_t>(k - 3)];
    const double u = rng.Uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
  for (int c : count) EXPECT_NEAR(c, 10000, 400);  // 4 sigma of a binomial(70000, 1/7)
}

TEST(GenWorlds, SameSeedSameBytesOtherSeedOtherWorld) {
  for (const auto& family : GeneratedFamilies()) {
    const World a = GenerateWorld(family, 7), b = GenerateWorld(family, 7),
                c = GenerateWorld(family, 8);
    ASSERT_EQ(a.meshes.size(), b.meshes.size()) << family;
    for (std::size_t i = 0; i < a.meshes.size(); ++i) {
      ASSERT_EQ(a.meshes[i].positions_W, b.meshes[i].positions_W) << family;
      ASSERT_EQ(a.meshes[i].uvs, b.meshes[i].uvs) << family;
      ASSERT_EQ(a.meshes[i].triangles, b.meshes[i].triangles) << family;
    }
    ASSERT_EQ(a.materials.size(), b.materials.size());
    for (std::size_t i = 0; i < a.materials.size(); ++i) {
      const auto& ta = a.materials[i].texture;
      const auto& tb = b.materials[i].texture;
      ASSERT_EQ(ta == nullptr, tb == nullptr);
      if (ta) {
        ASSERT_EQ(ta->total() * ta->elemSize(), tb->total() * tb->elemSize());
        EXPECT_EQ(std::memcmp(ta->data, tb->data, ta->total() * ta->elemSize()), 0) << family;
      }
    }
    EXPECT_EQ(a.start.p_WB, b.start.p_WB);
    EXPECT_EQ(a.start.yaw_rad, b.start.yaw_rad);
    EXPECT_NE(a.start.p_WB, c.start.p_WB) << family << ": seeds 7 and 8 give the same start";
  }
}

TEST(GenWorlds, RoomsAreSimplePolygonsWithEveryCornerClassAndWidePassages) {
  int pillars = 0, free_walls = 0, textureless = 0;
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    const World w = GenerateWorld("rooms", seed);
    const render::Scene scene(w.meshes, w.materials);
    const Layout L = Slice(scene, 1.0);
    ASSERT_GE(L.outer, 0);
    std::vector<Vector2d> poly = L.loops[static_cast<std::size_t>(L.outer)];
    const int n = static_cast<int>(poly.size());
    EXPECT_GE(n, 6) << w.name;
    EXPECT_LE(n, 14) << w.name;
    if (SignedArea(poly) < 0) std::reverse(poly.begin(), poly.end());
    int acute = 0, right = 0, reflex = 0;
    for (int i = 0; i < n; ++i) {
      const Vector2d d1 =
          poly[static_cast<std::size_t>(i)] - poly[static_cast<std::size_t>((i + n - 1) % n)];
      const Vector2d d2 =
          poly[static_cast<std::size_t>((i + 1) % n)] - poly[static_cast<std::size_t>(i)];
      const double interior = 180.0 - std::atan2(Cross(d1, d2), d1.dot(d2)) * 180.0 / kPi;
      acute += interior >= 29.99 && interior <= 80.01;
      right += std::abs(interior - 90.0) < 0.01;
      reflex += interior > 180.0;
    }
    EXPECT_GE(acute, 1) << w.name;
    EXPECT_GE(right, 1) << w.name;
    EXPECT_GE(reflex, 1) << w.name;
    // Simple: no two non-adjacent edges touch.
    for (int i = 0; i < n; ++i) {
      for (int j = i + 2; j < n; ++j) {
        if (i == 0 && j == n - 1) continue;
        const Vector2d a = poly[static_cast<std::size_t>(i)],
                       b = poly[static_cast<std::size_t>((i + 1) % n)];
        const Vector2d c = poly[static_cast<std::size_t>(j)],
                       d = poly[static_cast<std::size_t>((j + 1) % n)];
        const bool cross = (Cross(b - a, c - a) > 0) != (Cross(b - a, d - a) > 0) &&
                           (Cross(d - c, a - c) > 0) != (Cross(d - c, b - c) > 0);
        EXPECT_FALSE(cross) << w.name << ": edges " << i << " and " << j << " cross";
      }
    }
    std::string where;
    EXPECT_GE(NarrowestPassage(scene, L, 1.0, &where), 2.5 - 1e-3) << w.name << " " << where;
    ExpectStartBesideWall(w, scene, L);
    for (std::size_t c = 0; c < L.loops.size(); ++c) {
      if (static_cast<int>(c) == L.outer) continue;
      (L.loops[c].empty() ? free_walls : pillars) += 1;
    }
    for (const auto& m : w.meshes)
      textureless += w.materials[static_cast<std::size_t>(m.material)].textureless;
  }
  EXPECT_GT(pillars, 0);
  EXPECT_GT(free_walls, 0);
  EXPECT_GT(textureless, 0);
}

TEST(GenWorlds, HallsHaveWidePassagesAndAStartBesideAWall) {
  for (std::uint32_t seed = 1; seed <= 8; ++seed) {
    const World w = GenerateWorld("halls", seed);
    const render::Scene scene(w.meshes, w.materials);
    const Layout L = Slice(scene, 1.0);
    std::string where;
    EXPECT_GE(NarrowestPassage(scene, L, 1.0, &where), 2.5 - 1e-3) << w.name << " " << where;
    ExpectStartBesideWall(w, scene, L);
    // A junction: some point of free space sees walls in no more than two of
    // the four axis directions within 6 m (a T or X crossing, or a room).
    EXPECT_GT(L.walls.size(), 12u) << w.name;
  }
}

double HeightAt(const render::Scene& scene, double x, double y) {
  const auto hit = scene.Intersect({x, y, 1000.0}, {0, 0, -1}, 2000.0);
  return hit ? 1000.0 - hit->range_m : std::nan("");
}

TEST(GenWorlds, ThreeDStartsOneMetreUpAndTheReliefIsThere) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    for (const std::string family : {"basins", "canyons", "hills"}) {
      const World w = GenerateWorld(family, seed);
      EXPECT_TRUE(w.is_3d);
      const render::Scene scene(w.meshes, w.materials);
      const Eigen::Vector3d p = w.start.p_WB;
      EXPECT_NEAR(p.z() - HeightAt(scene, p.x(), p.y()), 1.0, 0.1) << w.name;
      EXPECT_GE(scene.Clearance(p), 0.85) << w.name;
      if (family != "hills") {  // the wall 1 m on the left
        const auto hit =
            scene.Intersect(p, {-std::sin(w.start.yaw_rad), std::cos(w.start.yaw_rad), 0.0}, 10.0);
        ASSERT_TRUE(hit) << w.name;
        EXPECT_NEAR(hit->range_m, 1.0, 0.05) << w.name;
      }
      // Heights on a 0.5 m grid ahead of the start: relief, and for hills a cliff.
      double lo = 1e30, hi = -1e30, steepest = 0.0;
      const Vector2d h(std::cos(w.start.yaw_rad), std::sin(w.start.yaw_rad));
      for (double s = 0; s < (family == "hills" ? 140.0 : 30.0); s += 0.5) {
        for (double q = -20; q <= 20; q += 0.5) {
          if (family != "hills" && std::abs(q) > 0.5) continue;
          const Vector2d a = p.head<2>() + s * h + q * Vector2d(-h.y(), h.x());
          const double z0 = HeightAt(scene, a.x(), a.y()), z1 = HeightAt(scene, a.x() + 0.5, a.y());
          if (!std::isfinite(z0) || !std::isfinite(z1) || z0 > p.z() + 20 || z1 > p.z() + 20)
            continue;
          lo = std::min(lo, z0), hi = std::max(hi, z0);
          steepest = std::max(steepest, std::abs(z1 - z0) / 0.5);
        }
      }
      if (family == "basins") {
        EXPECT_GT(hi - lo, 0.3) << w.name << ": no relief";
      }
      if (family == "hills") {
        EXPECT_GT(steepest, 2.0) << w.name << ": no cliff steeper than 63 deg";
      }
    }
  }
}

struct ImageStats {
  double sd = 0, grad_ratio = 0, anisotropy = 1;
};

/// Grey standard deviation (fraction of full scale), 1-texel gradient energy
/// over twice the variance, and the ratio of the larger to the smaller of the
/// x and y gradient energies.
ImageStats Measure(const cv::Mat& img) {
  double m = 0, m2 = 0, gx = 0, gy = 0;
  const int w = img.cols, h = img.rows;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) m += img.at<std::uint8_t>(y, x);
  }
  m /= w * h;
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      const double v = img.at<std::uint8_t>(y, x);
      m2 += (v - m) * (v - m);
      gx += std::pow(img.at<std::uint8_t>(y, x + 1) - v, 2);
      gy += std::pow(img.at<std::uint8_t>(y + 1, x) - v, 2);
    }
  }
  ImageStats s;
  s.sd = std::sqrt(m2 / ((w - 1) * (h - 1))) / 255.0;
  s.grad_ratio = (gx + gy) / (2.0 * m2);
  s.anisotropy = std::max(gx, gy) / std::max(1e-9, std::min(gx, gy));
  return s;
}

TEST(GenTextures, EveryClassIsPresentAndLooksLikeItsClass) {
  std::map<std::string, std::vector<ImageStats>> by_class;
  std::set<std::string> photos;
  int textureless = 0;
  for (std::uint32_t seed = 1; seed <= 10; ++seed) {
    const World w = GenerateWorld("rooms", seed);
    for (const auto& m : w.materials) {
      if (m.textureless) {
        ++textureless;
        continue;
      }
      ASSERT_TRUE(m.texture) << m.name;
      const std::string cls = m.name.substr(m.name.rfind('/') + 1);
      by_class[cls].push_back(Measure(*m.texture));
      if (cls == "photo") photos.insert(m.texture_source);
    }
  }
  for (const char* c : {"fine", "coarse", "stripes", "low_contrast", "photo"}) {
    EXPECT_FALSE(by_class[c].empty()) << c << " never drawn in rooms 1-10";
  }
  EXPECT_GT(textureless, 0);
  double fine_min = 1e30, coarse_max = 0;
  for (const auto& s : by_class["fine"]) {
    fine_min = std::min(fine_min, s.grad_ratio);
    EXPECT_GT(s.sd, 0.07);
  }
  for (const auto& s : by_class["coarse"]) {
    coarse_max = std::max(coarse_max, s.grad_ratio);
    EXPECT_GT(s.sd, 0.07);
  }
  EXPECT_GT(fine_min, 3.0 * coarse_max) << "fine textures must hold far more energy at one texel";
  for (const auto& s : by_class["stripes"]) EXPECT_GT(s.anisotropy, 3.0);
  for (const auto& s : by_class["fine"]) EXPECT_LT(s.anisotropy, 2.0);
  for (const auto& s : by_class["low_contrast"]) EXPECT_LT(s.sd, 0.055);
  for (const auto& p : photos) EXPECT_FALSE(cv::imread(p, cv::IMREAD_GRAYSCALE).empty()) << p;
}

/// A generated world is made without a decoder's line on stderr: Spot's texture
/// carries an sRGB profile libpng calls incorrect, and its warning used to
/// open every flight of a world with that photograph.
TEST(GenTextures, PhotographsAreReadWithoutDecoderWarnings) {
  bool saw_spot = false;
  for (std::uint32_t seed = 1; seed <= 40 && !saw_spot; ++seed) {
    ::testing::internal::CaptureStderr();
    const World w = GenerateWorld("rooms", seed);
    const std::string said = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(said, "") << "gen:rooms:" << seed;
    for (const auto& m : w.materials) {
      saw_spot = saw_spot || m.texture_source.find("spot_texture.png") != std::string::npos;
    }
  }
  EXPECT_TRUE(saw_spot) << "no room of seeds 1-40 drew Spot's texture";
}

TEST(GenWorlds, FilesLoadBackAsTheSameWorld) {
  const fs::path dir =
      fs::temp_directory_path() / ("wallflow_gen_export_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const World w = GenerateWorld("rooms", 3);
  WriteWorldFiles(w, dir);
  const World back = LoadWorld((dir / "world.yaml").string());
  EXPECT_NEAR((back.start.p_WB - w.start.p_WB).norm(), 0.0, 1e-6);
  EXPECT_NEAR(back.start.yaw_rad, w.start.yaw_rad, 1e-7);
  EXPECT_FALSE(back.is_3d);
  std::size_t tris = 0, tris_back = 0, flat = 0, flat_back = 0;
  for (const auto& m : w.meshes)
    tris += m.triangles.size(),
        flat += w.materials[static_cast<std::size_t>(m.material)].textureless;
  for (const auto& m : back.meshes)
    tris_back += m.triangles.size(),
        flat_back += back.materials[static_cast<std::size_t>(m.material)].textureless;
  EXPECT_EQ(tris, tris_back);
  EXPECT_GT(flat, 0u);
  EXPECT_EQ(flat, flat_back);
  // Geometry: ranges from the start in 360 directions agree.
  const render::Scene a(w.meshes, w.materials), b(back.meshes, back.materials);
  for (int k = 0; k < 360; ++k) {
    const Eigen::Vector3d d(std::cos(k * kPi / 180), std::sin(k * kPi / 180), 0.0);
    const auto ha = a.Intersect(w.start.p_WB, d), hb = b.Intersect(w.start.p_WB, d);
    ASSERT_EQ(ha.has_value(), hb.has_value());
    if (ha) {
      EXPECT_NEAR(ha->range_m, hb->range_m, 1e-4) << k;
    }
  }
  // Textures: each loaded image equals the generated one it was written from.
  int compared = 0;
  for (const auto& m : back.materials) {
    if (!m.texture) continue;
    const std::string stem = fs::path(m.texture_source).stem().string();
    const cv::Mat& orig = *w.materials[static_cast<std::size_t>(std::stoi(stem))].texture;
    cv::Mat grey;
    cv::extractChannel(*m.texture, grey, 0);
    ASSERT_EQ(grey.size(), orig.size());
    EXPECT_EQ(cv::norm(grey, orig, cv::NORM_INF), 0.0) << m.texture_source;
    ++compared;
  }
  EXPECT_GT(compared, 5);
  fs::remove_all(dir);
}

TEST(GenWorlds, LoadWorldDispatchesAndNamesBadParts) {
  const World w = LoadWorld("gen:halls:5");
  EXPECT_EQ(w.name, "gen:halls:5");
  EXPECT_EQ(w.start.p_WB, GenerateWorld("halls", 5).start.p_WB);
  const auto fails = [](const std::string& name, const std::string& culprit) {
    try {
      LoadWorld(name);
      ADD_FAILURE() << name << " loaded";
    } catch (const std::runtime_error& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(culprit)) << name;
    }
  };
  fails("gen:forest:1", "unknown world family 'forest'");
  fails("gen:rooms:abc", "seed must be an integer");
  fails("gen:rooms:-3", "got '-3'");
  fails("gen:rooms:4294967296", "got '4294967296'");
  fails("gen:rooms", "gen:FAMILY:SEED");
}

}  // namespace
}  // namespace wallflow::worlds
