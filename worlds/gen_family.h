#pragma once
/// \file
/// The generators of the families (internal to worlds/; see gen_worlds.h).

#include <cstdint>
#include <string>

#include "worlds/world.h"

namespace wallflow::worlds::gen {

World Rooms(std::uint32_t seed, const std::string& name);
World Halls(std::uint32_t seed, const std::string& name);
World Basins(std::uint32_t seed, const std::string& name);
World Canyons(std::uint32_t seed, const std::string& name);
World Hills(std::uint32_t seed, const std::string& name);

}  // namespace wallflow::worlds::gen
