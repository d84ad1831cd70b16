#pragma once
/// \file
/// Triangle meshes and their materials, in the world frame W (metres, Z up).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace wallflow::render {

/// A deterministic procedural texture, evaluated on the surface's (u, v)
/// coordinates in metres. Rich in spatial frequency so that optic flow can be
/// measured on it from near and far.
struct ProceduralTexture {
  bool enabled = false;
  double feature_size_m = 0.25;  ///< Scale of the coarsest features.
  std::uint32_t seed = 0;
};

/// Surface appearance. Exactly one of: textureless (flat albedo, no measurable
/// flow), an image texture (UV mapped, uv in [0,1]), or a procedural texture
/// (uv in metres). A material with none of the three is flat albedo too but not
/// flagged textureless: it is the caller's statement that decides the flag.
struct Material {
  std::string name;
  Eigen::Vector3f albedo_rgb{0.7f, 0.7f, 0.7f};  ///< Linear, in [0, 1].
  bool textureless = false;
  /// 8-bit BGR image (OpenCV order), shared between materials that use it.
  std::shared_ptr<const cv::Mat> texture;
  std::string texture_source;  ///< File path or "embedded:N", for messages.
  ProceduralTexture procedural;
};

/// An indexed triangle mesh in the world frame.
struct Mesh {
  std::string name;
  std::vector<Eigen::Vector3f> positions_W;
  std::vector<Eigen::Vector3i> triangles;  ///< Indices into positions_W.
  /// Per vertex; empty when none. Image textures: OpenGL/assimp convention,
  /// (0, 0) the image's bottom-left corner, v = 1 its top row, repeating.
  /// Procedural textures: metres on the surface (built-in walls: u along the
  /// wall, v up).
  std::vector<Eigen::Vector2f> uvs;
  int material = 0;                        ///< Index into the world's materials.
};

/// A segment of a horizontal slice through the meshes (for top-view maps).
struct Segment2 {
  Eigen::Vector2d a_W, b_W;
  int mesh = -1;
};

/// Segments where the plane z = height_m cuts the triangles of the meshes.
std::vector<Segment2> SliceAtHeight(const std::vector<Mesh>& meshes, double height_m);

}  // namespace wallflow::render
