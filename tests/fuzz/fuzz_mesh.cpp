// fuzz-link: fuzzlib_worlds
// Mesh files through our loader (assimp inside): the first byte picks the
// extension, which selects assimp's importer; the rest is the file.
#include <iterator>
#include <stdexcept>

#include "tests/fuzz/fuzz_util.h"
#include "worlds/world.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kExt[] = {".obj", ".ply", ".off", ".stl", ".gltf", ".glb",
                                     ".fbx", ".cob", ".dae", ".3ds", ".x", ".ms3d"};
  if (size < 1) return 0;
  const std::string ext = kExt[data[0] % std::size(kExt)];
  const std::string path = wallflow::fuzz::WriteInput(data + 1, size - 1, "mesh" + ext);
  try {
    wallflow::worlds::LoadWorld(path);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
