#include "worlds/primitives.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "worlds/limits.h"

namespace wallflow::worlds {
namespace {

/// Panels keep triangles short so that float barycentrics stay precise along
/// 200 m walls (texture lookups at ~1e-6 m rather than ~1e-5 m).
constexpr double kMaxPanel_m = 5.0;

/// Appends the wall stretch [s0, s1] (metres along the wall) as panels.
void AppendStretch(render::Mesh& m, const Eigen::Vector2d& a_W, const Eigen::Vector2d& t_W,
                   double s0, double s1, double base_m, double height_m) {
  const int n = std::max(1, static_cast<int>(std::ceil((s1 - s0) / kMaxPanel_m - 1e-9)));
  const int first = static_cast<int>(m.positions_W.size());
  for (int i = 0; i <= n; ++i) {
    const double s = s0 + (s1 - s0) * i / n;
    const Eigen::Vector2d p = a_W + s * t_W;
    m.positions_W.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(base_m));
    m.positions_W.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(base_m + height_m));
    m.uvs.emplace_back(static_cast<float>(s), 0.0f);
    m.uvs.emplace_back(static_cast<float>(s), static_cast<float>(height_m));
  }
  for (int i = 0; i < n; ++i) {
    const int b0 = first + 2 * i, t0 = b0 + 1, b1 = b0 + 2, t1 = b0 + 3;
    m.triangles.emplace_back(b0, b1, t1);
    m.triangles.emplace_back(b0, t1, t0);
  }
}

}  // namespace

void AddWall(std::vector<render::Mesh>& meshes, const std::string& name, const Eigen::Vector2d& a_W,
             const Eigen::Vector2d& b_W, double base_m, double height_m, int material,
             const std::vector<WallGap>& gaps, int gap_material) {
  const double length = (b_W - a_W).norm();
  if (!(length > 0.0) || !std::isfinite(length)) {
    throw std::invalid_argument("wall '" + name + "': end points coincide or are not finite");
  }
  if (!(height_m > 0.0) || !std::isfinite(height_m) || !std::isfinite(base_m)) {
    throw std::invalid_argument("wall '" + name + "': height must be finite and > 0, got " +
                                std::to_string(height_m));
  }
  // Before the panels are counted (an int): a wall beyond the world's extent would
  // need more of them than an int holds (fuzz_scene, corpus/scene/wall_beyond_extent).
  const double extent = std::max({a_W.cwiseAbs().maxCoeff(), b_W.cwiseAbs().maxCoeff(),
                                  std::abs(base_m), std::abs(base_m + height_m)});
  if (!(extent <= kMaxWorldCoordinate_m)) {
    throw std::invalid_argument("wall '" + name + "': reaches " + std::to_string(extent) +
                                " m from the origin, beyond kMaxWorldCoordinate_m = 1e5 m");
  }
  std::vector<WallGap> sorted = gaps;
  std::sort(sorted.begin(), sorted.end(),
            [](const WallGap& x, const WallGap& y) { return x.begin_m < y.begin_m; });
  double prev = 0.0;
  for (const WallGap& g : sorted) {
    if (!(g.begin_m >= prev) || !(g.end_m > g.begin_m) || !(g.end_m <= length + 1e-9)) {
      throw std::invalid_argument("wall '" + name + "': textureless section [" +
                                  std::to_string(g.begin_m) + ", " + std::to_string(g.end_m) +
                                  "] m must lie within [0, " + std::to_string(length) +
                                  "] m and not overlap another");
    }
    prev = g.end_m;
  }
  if (!sorted.empty() && gap_material < 0) {
    throw std::invalid_argument("wall '" + name + "': textureless sections need a material");
  }
  const Eigen::Vector2d t_W = (b_W - a_W) / length;
  render::Mesh textured;
  textured.name = name;
  textured.material = material;
  double s = 0.0;
  int k = 0;
  for (const WallGap& g : sorted) {
    if (g.begin_m > s) AppendStretch(textured, a_W, t_W, s, g.begin_m, base_m, height_m);
    render::Mesh gap;
    gap.name = name + "/textureless" + std::to_string(k++);
    gap.material = gap_material;
    AppendStretch(gap, a_W, t_W, g.begin_m, std::min(g.end_m, length), base_m, height_m);
    meshes.push_back(std::move(gap));
    s = g.end_m;
  }
  if (s < length) AppendStretch(textured, a_W, t_W, s, length, base_m, height_m);
  if (!textured.triangles.empty()) meshes.push_back(std::move(textured));
}

void AppendGridTriangles(int nx, int ny, render::Mesh& m) {
  const auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  }
}

render::Mesh MakeQuad(const std::string& name, double size_x_m, double size_y_m,
                      const Eigen::Isometry3d& X_WF, int material, double tile_m) {
  if (!(size_x_m > 0.0) || !(size_y_m > 0.0) || !std::isfinite(size_x_m) ||
      !std::isfinite(size_y_m)) {
    throw std::invalid_argument("quad '" + name + "': size must be finite and > 0");
  }
  render::Mesh m;
  m.name = name;
  m.material = material;
  const int nx = std::max(1, static_cast<int>(std::ceil(size_x_m / tile_m)));
  const int ny = std::max(1, static_cast<int>(std::ceil(size_y_m / tile_m)));
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const Eigen::Vector3d p_F(size_x_m * (static_cast<double>(i) / nx - 0.5),
                                size_y_m * (static_cast<double>(j) / ny - 0.5), 0.0);
      m.positions_W.push_back((X_WF * p_F).cast<float>());
      m.uvs.emplace_back(static_cast<float>(p_F.x()), static_cast<float>(p_F.y()));
    }
  }
  AppendGridTriangles(nx, ny, m);
  return m;
}

render::Mesh MakeBox(const std::string& name, const Eigen::Vector3d& size_m,
                     const Eigen::Isometry3d& X_WF, int material) {
  if (!(size_m.array() > 0.0).all() || !size_m.allFinite()) {
    throw std::invalid_argument("box '" + name + "': size must be finite and > 0");
  }
  render::Mesh m;
  m.name = name;
  m.material = material;
  const Eigen::Vector3d h = 0.5 * size_m;
  // Each face: outward normal axis n (sign s), and two in-face axes (a, b) with
  // a x b = s * e_n so that the winding (0,1,2),(0,2,3) faces outward.
  for (int n = 0; n < 3; ++n) {
    for (int s : {-1, 1}) {
      int a = (n + 1) % 3, b = (n + 2) % 3;
      if (s < 0) std::swap(a, b);
      const int first = static_cast<int>(m.positions_W.size());
      const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (const auto& c : corners) {
        Eigen::Vector3d p_F;
        p_F[n] = s * h[n];
        p_F[a] = c[0] * h[a];
        p_F[b] = c[1] * h[b];
        m.positions_W.push_back((X_WF * p_F).cast<float>());
        m.uvs.emplace_back(static_cast<float>(p_F[a] + h[a]), static_cast<float>(p_F[b] + h[b]));
      }
      m.triangles.emplace_back(first, first + 1, first + 2);
      m.triangles.emplace_back(first, first + 2, first + 3);
    }
  }
  return m;
}

render::Material ProceduralMaterial(const std::string& name, std::uint32_t seed,
                                    double feature_size_m) {
  render::Material mat;
  mat.name = name;
  mat.procedural.enabled = true;
  mat.procedural.seed = seed;
  mat.procedural.feature_size_m = feature_size_m;
  return mat;
}

render::Material TexturelessMaterial(const std::string& name) {
  render::Material mat;
  mat.name = name;
  mat.textureless = true;
  mat.albedo_rgb = {0.5f, 0.5f, 0.5f};
  return mat;
}

}  // namespace wallflow::worlds
