#pragma once
/// \file
/// Generated worlds, deterministic by seed: `--world gen:FAMILY:SEED` wherever a
/// world is accepted. Families (docs/worlds.md): 2D `rooms` (random simple
/// polygons with acute, right and reflex corners, pillars, free-standing walls,
/// textureless sections) and `halls` (corridors with bends, junctions,
/// doorways and rooms); 3D `basins` (walled areas with a rolling floor),
/// `canyons` (bending, varying width) and `hills` (terrain with cliffs). Every
/// surface draws its own texture (gen_textures.h). Seeds 1-200 are for
/// development, 1001-1100 for reporting only (docs/generalization.md).

#include <cstdint>
#include <string>
#include <vector>

#include "worlds/world.h"

namespace wallflow::worlds {

/// rooms, halls, basins, canyons, hills.
const std::vector<std::string>& GeneratedFamilies();

/// True for names starting with "gen:".
bool IsGeneratedWorldName(const std::string& name);

/// One world of a family. Throws std::invalid_argument naming an unknown family.
World GenerateWorld(const std::string& family, std::uint32_t seed);

/// "gen:FAMILY:SEED" (SEED a decimal integer in [0, 2^32)). Throws
/// std::invalid_argument with a one-line message naming the bad part.
World MakeGeneratedWorld(const std::string& name);

/// A seed as text: decimal digits, value < 2^32. Throws std::invalid_argument
/// "context: seed must be ...".
std::uint32_t ParseGenSeed(const std::string& text, const std::string& context);

}  // namespace wallflow::worlds
