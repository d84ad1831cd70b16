// Dispatch of `gen:FAMILY:SEED` names to the family generators.

#include "worlds/gen_worlds.h"

#include <stdexcept>

#include "worlds/gen_family.h"

namespace wallflow::worlds {

const std::vector<std::string>& GeneratedFamilies() {
  static const std::vector<std::string> families = {"rooms", "halls", "basins", "canyons", "hills"};
  return families;
}

bool IsGeneratedWorldName(const std::string& name) { return name.rfind("gen:", 0) == 0; }

World GenerateWorld(const std::string& family, std::uint32_t seed) {
  const std::string name = "gen:" + family + ":" + std::to_string(seed);
  if (family == "rooms") return gen::Rooms(seed, name);
  if (family == "halls") return gen::Halls(seed, name);
  if (family == "basins") return gen::Basins(seed, name);
  if (family == "canyons") return gen::Canyons(seed, name);
  if (family == "hills") return gen::Hills(seed, name);
  std::string list;
  for (const auto& f : GeneratedFamilies()) list += (list.empty() ? "" : ", ") + f;
  throw std::invalid_argument("unknown world family '" + family + "' (known: " + list + ")");
}

/// Parses a seed: decimal digits only, value < 2^32.
std::uint32_t ParseGenSeed(const std::string& text, const std::string& context) {
  std::uint64_t v = 0;
  bool ok = !text.empty() && text.size() <= 10;
  for (char c : text) {
    ok = ok && c >= '0' && c <= '9';
    if (ok) v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  if (!ok || v > 0xFFFFFFFFULL) {
    throw std::invalid_argument(context + ": seed must be an integer in [0, 2^32), got '" + text +
                                "'");
  }
  return static_cast<std::uint32_t>(v);
}

World MakeGeneratedWorld(const std::string& name) {
  const auto colon = name.find(':', 4);
  if (!IsGeneratedWorldName(name) || colon == std::string::npos) {
    throw std::invalid_argument("'" + name + "': a generated world is gen:FAMILY:SEED");
  }
  const std::string family = name.substr(4, colon - 4);
  const std::uint32_t seed = ParseGenSeed(name.substr(colon + 1), "'" + name + "'");
  try {
    return GenerateWorld(family, seed);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("'" + name + "': " + e.what());
  }
}

}  // namespace wallflow::worlds
