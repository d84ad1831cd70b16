// libFuzzer target: arbitrary bytes as an MP4/QuickTime file with a GPMF
// track (apps/io/telemetry.h), and as one GPMF payload (apps/io/gpmf.h).
// Every malformed input must end in a std::runtime_error (Mp4Error,
// GpmfError, NoTelemetryError); anything else (a crash, a sanitizer report,
// another exception type, a hang, unbounded memory) is a bug. Seeds:
// tests/fuzz/corpus/gpmf/ (README.md there says how they were cut).
// fuzz-link: wallflow::io
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>

#include "apps/io/gpmf.h"
#include "apps/io/mp4_boxes.h"
#include "apps/io/telemetry.h"

namespace {

void ExerciseEntries(const std::vector<wallflow::io::GpmfEntry>& entries) {
  std::string type;
  for (const auto& e : entries) {
    if (e.type == 0) {
      ExerciseEntries(e.children);
      continue;
    }
    if (e.key == "TYPE" && e.type == 'c') type = wallflow::io::GpmfString(e);
    try {
      std::size_t per = 0;
      (void)wallflow::io::GpmfNumbers(e, "fuzz", &per, type);
    } catch (const wallflow::io::GpmfError&) {
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  try {
    const wallflow::io::Telemetry t = wallflow::io::ReadTelemetry(wallflow::io::MemorySource(bytes, "fuzz.mp4"));
    for (const auto& s : t.streams) {
      (void)wallflow::io::CameraAxesOf(s);
      (void)wallflow::io::StreamCsv(s, "t_s");
    }
    (void)wallflow::io::TelemetryJson(t);
  } catch (const std::runtime_error&) {
  }
  try {
    ExerciseEntries(wallflow::io::ParseGpmf(bytes, 0, "fuzz.gpmf"));
  } catch (const wallflow::io::GpmfError&) {
  }
  return 0;
}
