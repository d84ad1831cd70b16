#pragma once
/// \file
/// A world: meshes, materials and what a user needs to fly in it.

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "render/mesh.h"

namespace wallflow::worlds {

/// A suggested start for the vehicle: position p_WB (m) and yaw (rad, heading
/// about +z_W from +x_W). Built-in 2D worlds start 1 m from a wall, parallel to
/// it, wall on the left (bearing +pi/2), at 1 m height; see docs/worlds.md.
struct StartPose {
  Eigen::Vector3d p_WB{0, 0, 1};
  double yaw_rad = 0.0;
};

struct World {
  std::string name;                          ///< Built-in name or file path.
  std::vector<render::Mesh> meshes;
  std::vector<render::Material> materials;
  StartPose start;
  bool is_3d = false;                        ///< Terrain/canyon/plane: meant for --controller 3d.
};

/// Names of the built-in worlds, for --help and error messages.
std::vector<std::string> BuiltinWorldNames();

/// A built-in world generated in code. Throws std::invalid_argument naming the
/// unknown name and listing the known ones.
World MakeBuiltinWorld(const std::string& name);

struct LoadOptions {
  bool allow_missing_textures = false;  ///< Render missing textures flat, with a warning.
  /// Polled between scene entries and mesh nodes: when it returns true, loading
  /// stops with "interrupted while loading ..." (the commands pass their Ctrl-C flag).
  std::function<bool()> interrupted = nullptr;
  /// Mesh files are read by assimp in a child process (worlds/child_process.h)
  /// whose crash, hang or memory exhaustion on a malformed file becomes an
  /// error naming the file; false reads them in this process.
  bool isolate_importer = true;
  /// The child's deadline, seconds: a mesh file not read by then is refused.
  /// 0: ImporterDeadline_s of the file's size (20 s and 1 s per MiB), so that a
  /// small malformed file on which assimp hangs is refused within 20 s.
  double importer_timeout_s = 0.0;
  /// Most triangles the world may have; 0 for kMaxWorldTriangles
  /// (worlds/limits.h). A larger mesh is legitimate if the machine has the
  /// memory for it (about 150 bytes a triangle): `--max-triangles` sets this.
  std::size_t max_triangles = 0;
};

/// --world NAME|FILE: a built-in name, gen:FAMILY:SEED (worlds/gen_worlds.h), a
/// mesh file assimp reads, or a YAML scene (.yaml/.yml). Throws
/// std::runtime_error with a one-line message naming the file, also when the
/// world breaks a limit of worlds/limits.h.
World LoadWorld(const std::string& name_or_path, const LoadOptions& options = {});

}  // namespace wallflow::worlds
