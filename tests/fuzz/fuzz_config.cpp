// fuzz-link: fuzzlib_config
// --config files: a YAML mapping read into option settings, or a
// std::runtime_error naming the file.
#include <stdexcept>

#include "apps/cli/config.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = wallflow::fuzz::WriteInput(data, size, "config.yaml");
  try {
    wallflow::loop::ReadConfigFile(path);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
