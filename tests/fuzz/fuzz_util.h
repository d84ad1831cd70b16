#pragma once
/// \file
/// Helpers for the libFuzzer targets: the loaders under test read files, so the
/// input bytes are written to a file in a per-process scratch folder.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace wallflow::fuzz {

/// Writes data[0, size) to NAME in the process's scratch folder; returns its path.
inline std::string WriteInput(const std::uint8_t* data, std::size_t size, const std::string& name) {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() /
             ("wallflow_fuzz_" + std::to_string(static_cast<long>(::getpid())));
    std::filesystem::create_directories(d);
    return d;
  }();
  const std::filesystem::path path = dir / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path.string();
}

}  // namespace wallflow::fuzz
