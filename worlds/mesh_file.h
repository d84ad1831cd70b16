#pragma once
/// \file
/// Mesh files through assimp (OBJ, PLY, glTF/GLB, FBX, STL, ...), with their
/// materials and textures, into the world frame W (Z up).

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "render/mesh.h"
#include "worlds/world.h"

namespace wallflow::worlds {

/// Which axis of the file's frame F points up.
enum class UpAxis {
  kAuto,  ///< glTF/GLB: Y (the glTF spec); FBX: its UpAxis metadata; others: Z.
  kZ,     ///< Used as is.
  kY,     ///< Converted by R_WF = Rx(+90 deg): (x, y, z)_F -> (x, -z, y)_W, as Blender does.
};

/// Reads `path` and appends its triangle meshes (node transforms applied, then the
/// up-axis conversion, then X_WF) and its materials to `meshes` / `materials`;
/// mesh.material indexes `materials`. Image textures are 8-bit BGR; UVs keep
/// assimp's (OpenGL) convention: (0, 0) the image's bottom-left corner, v = 1 its
/// top row (glTF's top-left origin is converted by assimp on import). Throws std::runtime_error with
/// a one-line message naming the file: unreadable or malformed (assimp's reason),
/// no triangles, non-finite vertices, a missing texture file (unless
/// options.allow_missing_textures: then flat, with a warning on stderr).
void AppendMeshFile(const std::string& path, const Eigen::Affine3d& X_WF, UpAxis up,
                    const LoadOptions& options, std::vector<render::Mesh>& meshes,
                    std::vector<render::Material>& materials);

/// The importer's default deadline for a file of `bytes`: 20 s, and 1 s more for
/// each MiB begun (assimp reads tens of MiB a second; a 4 M triangle OBJ is about
/// 250 MiB).
double ImporterDeadline_s(std::uintmax_t bytes);

/// Reads an image file as an 8-bit BGR texture; throws std::runtime_error naming
/// the file if it is missing or cannot be decoded.
render::Material WithTextureFile(render::Material material, const std::string& path);

}  // namespace wallflow::worlds
