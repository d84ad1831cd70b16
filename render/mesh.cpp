#include "render/mesh.h"

#include <array>
#include <cmath>

namespace wallflow::render {

std::vector<Segment2> SliceAtHeight(const std::vector<Mesh>& meshes, double height_m) {
  std::vector<Segment2> out;
  for (std::size_t mi = 0; mi < meshes.size(); ++mi) {
    const Mesh& mesh = meshes[mi];
    const int n_vertices = static_cast<int>(mesh.positions_W.size());
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      if ((tri.array() < 0).any() || (tri.array() >= n_vertices).any()) continue;
      std::array<Eigen::Vector3d, 3> p;
      std::array<double, 3> d;
      for (int k = 0; k < 3; ++k) {
        p[k] = mesh.positions_W[tri[k]].cast<double>();
        d[k] = p[k].z() - height_m;
      }
      // Triangles in the plane (horizontal floors at exactly this height) have
      // no outline to contribute: they are areas, not walls.
      if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0) continue;
      std::array<Eigen::Vector2d, 3> cut;
      int n = 0;
      for (int k = 0; k < 3; ++k) {
        const int j = (k + 1) % 3;
        if (d[k] == 0.0) {
          cut[n++] = p[k].head<2>();
        } else if ((d[k] < 0.0 && d[j] > 0.0) || (d[k] > 0.0 && d[j] < 0.0)) {
          const double s = d[k] / (d[k] - d[j]);
          cut[n++] = (p[k] + s * (p[j] - p[k])).head<2>();
        }
        if (n == 3) break;
      }
      // n == 1: the plane touches a single vertex. n == 2: a proper cut, or an
      // edge lying in the plane (both its vertices at d = 0).
      if (n >= 2 && cut[0] != cut[1]) out.push_back({cut[0], cut[1], static_cast<int>(mi)});
    }
  }
  return out;
}

}  // namespace wallflow::render
