#pragma once
/// \file
/// A world written as files that assimp and the YAML scene loader read back:
/// world.obj + world.mtl (textured surfaces, each texture a PNG under
/// textures/), textureless.obj + textureless.mtl (the textureless surfaces),
/// and world.yaml, the scene that loads both (the latter flagged textureless)
/// with the world's start pose and is_3d.

#include <filesystem>
#include <string>

#include "worlds/world.h"

namespace wallflow::worlds {

/// Writes those files into `dir` (which must exist). Image-textured materials
/// get map_Kd textures/<index>.png; others Kd = albedo only. Throws
/// std::runtime_error naming a file that cannot be written.
void WriteWorldFiles(const World& world, const std::filesystem::path& dir);

}  // namespace wallflow::worlds
