// fuzz-link: fuzzlib_vision
// Camera specs and Kannala-Brandt calibration YAML: the first byte chooses a
// spec string (the rest of the input) or a kb: file (the rest written to it).
#include <stdexcept>

#include "tests/fuzz/fuzz_util.h"
#include "vision/camera_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::string spec;
  if (data[0] & 1) {
    spec.assign(reinterpret_cast<const char*>(data + 1), size - 1);
  } else {
    spec = "kb:" + wallflow::fuzz::WriteInput(data + 1, size - 1, "kb.yaml");
  }
  try {
    const auto model = wallflow::vision::CameraModel::Parse(spec);
    // Every pixel centre of a small model must map to a unit ray or none.
    if (model.width() * static_cast<long>(model.height()) <= 4096) {
      for (int r = 0; r < model.height(); ++r) {
        for (int c = 0; c < model.width(); ++c) {
          if (const auto ray = model.PixelToRay({c + 0.5, r + 0.5})) {
            if (!(std::abs(ray->norm() - 1.0) < 1e-6)) __builtin_trap();
          }
        }
      }
    }
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  }
  return 0;
}
