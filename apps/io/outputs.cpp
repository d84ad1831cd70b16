#include "apps/io/outputs.h"

#include <chrono>
#include <ctime>
#include <fmt/format.h>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <unistd.h>

namespace wallflow::loop {
namespace fs = std::filesystem;

void WriteFileAtomic(const fs::path& path, const std::string& contents) {
  const fs::path tmp = path.parent_path() / fmt::format(".{}.tmp-{}", path.filename().string(),
                                                        static_cast<long>(::getpid()));
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(fmt::format("{}: cannot open for writing", tmp.string()));
    f.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    f.flush();
    if (!f) throw std::runtime_error(fmt::format("{}: write failed", tmp.string()));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(fmt::format("{}: cannot rename into place", path.string()));
  }
}

fs::path DefaultOutDir(const std::string& command) {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  fs::path base = fs::path("runs") / fmt::format("{}-{}", command, stamp);
  fs::path candidate = base;
  for (int n = 2; fs::exists(candidate); ++n) candidate = fmt::format("{}-{}", base.string(), n);
  return candidate;
}

OutputDir::OutputDir(fs::path final_dir) : final_dir_(std::move(final_dir)) {
  std::error_code ec;
  if (fs::exists(final_dir_, ec)) {
    if (!fs::is_directory(final_dir_, ec)) {
      throw std::runtime_error(
          fmt::format("--out {}: exists and is not a folder", final_dir_.string()));
    }
    work_dir_ = final_dir_;
    return;
  }
  fs::path parent = final_dir_.parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("--out {}: cannot create {}: {}", final_dir_.string(), parent.string(),
                    ec.message()));
  }
  work_dir_ = parent / fmt::format(".{}.partial-{}", final_dir_.filename().string(),
                                   static_cast<long>(::getpid()));
  fs::remove_all(work_dir_, ec);
  fs::create_directory(work_dir_, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("--out {}: cannot create a folder: {}", final_dir_.string(), ec.message()));
  }
  staged_ = true;
}

OutputDir::OutputDir(OutputDir&& other) noexcept
    : final_dir_(std::move(other.final_dir_)),
      work_dir_(std::move(other.work_dir_)),
      staged_(other.staged_),
      committed_(other.committed_) {
  other.staged_ = false;
  other.committed_ = true;
}

OutputDir::~OutputDir() {
  if (staged_ && !committed_) {
    std::error_code ec;
    fs::remove_all(work_dir_, ec);
  }
}

fs::path OutputDir::Path(const std::string& file_name) const { return work_dir_ / file_name; }

void OutputDir::Commit() {
  if (committed_) return;
  if (staged_) {
    std::error_code ec;
    fs::rename(work_dir_, final_dir_, ec);
    if (ec) {
      throw std::runtime_error(fmt::format("--out {}: cannot move outputs into place: {}",
                                           final_dir_.string(), ec.message()));
    }
    work_dir_ = final_dir_;
  }
  committed_ = true;
}

}  // namespace wallflow::loop
