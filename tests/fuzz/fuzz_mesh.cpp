// fuzz-link: fuzzlib_worlds
// Mesh files through our loader (assimp inside): the first byte picks the
// extension, which selects assimp's importer; the rest is the file. The file
// goes the way a user's does: our checks, then assimp in a child process whose
// crash or hang must come back as an error (the deadline is below libFuzzer's
// -timeout of ./run fuzz). Our conversion of assimp's scene runs in that child
// too: a sanitizer's report there ends the child, and its last line ("SUMMARY:
// AddressSanitizer: ...") comes back as the ChildFailure's last words, which is
// made a finding here. (Not from what(): assimp's messages quote the file, and
// the fuzzer soon learned to write "Sanitizer" into one.)
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <stdexcept>

#include "tests/fuzz/fuzz_util.h"
#include "worlds/child_process.h"
#include "worlds/world.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kExt[] = {".obj", ".ply", ".off", ".stl", ".gltf", ".glb",
                                     ".fbx", ".cob", ".dae", ".3ds", ".x", ".ms3d"};
  if (size < 1) return 0;
  const std::string ext = kExt[data[0] % std::size(kExt)];
  const std::string path = wallflow::fuzz::WriteInput(data + 1, size - 1, "mesh" + ext);
  try {
    wallflow::worlds::LoadWorld(path, {.importer_timeout_s = 10.0});
  } catch (const wallflow::worlds::ChildFailure& e) {
    const std::string& said = e.last_words();
    if (said.rfind("SUMMARY: ", 0) == 0 && said.find("Sanitizer") != std::string::npos) {
      std::fprintf(stderr, "a sanitizer reported in the importer's child: %s\n", e.what());
      std::abort();
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
