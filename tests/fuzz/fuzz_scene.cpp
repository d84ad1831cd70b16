// fuzz-link: fuzzlib_worlds
// YAML scenes through LoadWorld: any bytes must give a world within the limits
// of worlds/limits.h or a std::runtime_error, nothing else.
#include <stdexcept>

#include "tests/fuzz/fuzz_util.h"
#include "worlds/world.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = wallflow::fuzz::WriteInput(data, size, "scene.yaml");
  try {
    // A triangle budget well below kMaxWorldTriangles: the same checks, but an
    // input that tessellates up to the budget costs a tenth of a second, not
    // seconds (the corpus gathers such inputs, and they set the run's pace).
    wallflow::worlds::LoadWorld(path, {.max_triangles = 200'000});
  } catch (const std::runtime_error&) {
  }
  return 0;
}
