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
#include <system_error>

namespace wallflow::fuzz {

/// The process's scratch folder under the system's temporary directory, created on
/// first use and removed with what it holds when the process exits normally.
class ScratchFolder {
 public:
  ScratchFolder()
      : path_(std::filesystem::temp_directory_path() /
              ("wallflow_fuzz_" + std::to_string(static_cast<long>(::getpid())))) {
    std::filesystem::create_directories(path_);
  }
  ~ScratchFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// Writes data[0, size) to NAME in the process's scratch folder; returns its path.
inline std::string WriteInput(const std::uint8_t* data, std::size_t size, const std::string& name) {
  static const ScratchFolder dir;
  const std::filesystem::path path = dir.path() / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path.string();
}

}  // namespace wallflow::fuzz
