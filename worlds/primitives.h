#pragma once
/// \file
/// Geometric primitives shared by the built-in worlds and the YAML scenes. All
/// produce meshes in the world frame W (metres, Z up) with UVs in metres, for a
/// procedural texture.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "render/mesh.h"

namespace wallflow::worlds {

/// A textureless stretch of a wall, [begin_m, end_m] measured along the wall
/// from its first end point.
struct WallGap {
  double begin_m = 0.0;
  double end_m = 0.0;
};

/// A vertical wall from a_W to b_W (horizontal end points) between base_m and
/// base_m + height_m: a zero-thickness quad (two-sided for Embree), cut into
/// panels of at most kMaxPanel_m. UVs in metres: u along the wall from a_W, v up
/// from base_m. Adds one mesh using `material`, and, for each gap, a mesh using
/// `gap_material` (the gaps must lie within the wall and not overlap; throws
/// std::invalid_argument otherwise, naming `name`).
void AddWall(std::vector<render::Mesh>& meshes, const std::string& name, const Eigen::Vector2d& a_W,
             const Eigen::Vector2d& b_W, double base_m, double height_m, int material,
             const std::vector<WallGap>& gaps = {}, int gap_material = -1);

/// A flat rectangle of size_x_m by size_y_m centred on the origin of its frame,
/// in its z = 0 plane, normal +z, tiled into squares of at most tile_m; UVs are
/// the frame's (x, y) in metres. Transformed by X_WF.
render::Mesh MakeQuad(const std::string& name, double size_x_m, double size_y_m,
                      const Eigen::Isometry3d& X_WF, int material, double tile_m = 10.0);

/// An axis-aligned box (in its frame F) of the given size centred on F's origin,
/// 24 vertices (each face its own, so UVs are in metres on each face), outward
/// winding; UVs in metres from each face's corner. Transformed by X_WF.
render::Mesh MakeBox(const std::string& name, const Eigen::Vector3d& size_m,
                     const Eigen::Isometry3d& X_WF, int material);

/// The two triangles of each cell of an (nx + 1) x (ny + 1) vertex grid stored
/// row by row (vertex i + j (nx + 1)), appended to m.triangles, anticlockwise
/// seen from +z of the grid's (i, j) frame.
void AppendGridTriangles(int nx, int ny, render::Mesh& m);

/// A height field z = height(x, y) on [x0, x1] x [y0, y1] with spacing step_m;
/// UVs are (x, y) in metres.
template <typename HeightFn>
render::Mesh MakeHeightField(const std::string& name, double x0, double x1, double y0, double y1,
                             double step_m, HeightFn height, int material) {
  render::Mesh m;
  m.name = name;
  m.material = material;
  const int nx = static_cast<int>(std::ceil((x1 - x0) / step_m));
  const int ny = static_cast<int>(std::ceil((y1 - y0) / step_m));
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = x0 + (x1 - x0) * i / nx, y = y0 + (y1 - y0) * j / ny;
      m.positions_W.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                 static_cast<float>(height(x, y)));
      m.uvs.emplace_back(static_cast<float>(x), static_cast<float>(y));
    }
  }
  AppendGridTriangles(nx, ny, m);
  return m;
}

/// A material with an enabled procedural texture.
render::Material ProceduralMaterial(const std::string& name, std::uint32_t seed,
                                    double feature_size_m);

/// A flat material flagged textureless (no measurable flow).
render::Material TexturelessMaterial(const std::string& name);

}  // namespace wallflow::worlds
