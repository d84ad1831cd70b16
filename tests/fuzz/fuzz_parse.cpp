// fuzz-link: fuzzlib_parse
// Command-line values: durations, angles, pose lists and bearing ranges. Each
// parser returns a finite value or throws std::invalid_argument.
#include <cmath>
#include <stdexcept>
#include <string_view>

#include "apps/io/parse.h"

namespace {
void Check(bool ok) {
  if (!ok) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  namespace loop = wallflow::loop;
  try {
    const double d = loop::ParseDurationS(text, "--duration");
    Check(std::isfinite(d) && d > 0.0);
  } catch (const std::invalid_argument&) {
  }
  try {
    Check(std::isfinite(loop::ParseAngleRad(text, "--angle")));
  } catch (const std::invalid_argument&) {
  }
  try {
    const auto pose = loop::ParseList(text, "--pose", 4, 6, 3);
    Check(pose.size() >= 4 && pose.size() <= 6);
    for (double v : pose) Check(std::isfinite(v));
  } catch (const std::invalid_argument&) {
  }
  try {
    for (const auto& [lo, hi] : loop::ParseRanges(text, "--bearings")) Check(hi > lo);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
