// fuzz-link: fuzzlib_vision
// The gyro CSV reader and the --gyro-axes parser.
#include <stdexcept>

#include "tests/fuzz/fuzz_util.h"
#include "vision/gyro_log.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    wallflow::vision::GyroAxisMap::Parse(text.substr(0, text.find('\n')));
  } catch (const std::invalid_argument&) {
  }
  try {
    const auto log = wallflow::vision::GyroLog::ReadCsv(wallflow::fuzz::WriteInput(data, size, "gyro.csv"));
    if (log.size() == 0 || !(log.t_end_s() >= log.t_begin_s())) __builtin_trap();
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  }
  return 0;
}
