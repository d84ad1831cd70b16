#include "apps/io/outputs.h"

#include <chrono>
#include <ctime>
#include <fmt/format.h>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <csignal>
#include <cerrno>
#include <cstdio>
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

namespace {
bool g_force = false;

/// Inside every staging folder: marks it as ours, so that only folders this
/// program made are ever removed as stale.
constexpr const char* kMarker = ".wallflow-staging";
constexpr std::size_t kMaxFileName = 255;  // NAME_MAX on Linux file systems.

bool ProcessAlive(long pid) { return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM); }

/// The PID of a staging folder name ".X.partial-PID", or 0 if it is not one.
long StagingPid(const std::string& name) {
  const auto at = name.rfind(".partial-");
  if (name.size() < 2 || name[0] != '.' || at == std::string::npos || at == 0) return 0;
  const std::string digits = name.substr(at + 9);
  if (digits.empty() || digits.size() > 9 ||
      digits.find_first_not_of("0123456789") != std::string::npos) {
    return 0;
  }
  return std::stol(digits);
}
}  // namespace

void SetForceOutputs(bool force) { g_force = force; }
bool ForceOutputs() { return g_force; }

void CheckNotFilesystemRoot(const fs::path& dir) {
  std::error_code ec;
  fs::path resolved = fs::weakly_canonical(fs::absolute(dir, ec), ec);
  if (ec) resolved = fs::absolute(dir).lexically_normal();
  if (resolved == resolved.root_path() || resolved.relative_path().empty()) {
    throw std::runtime_error(
        fmt::format("--out {}: is the filesystem root; name a folder for the outputs", dir.string()));
  }
}

std::string OutputDir::StagingName(const std::string& name, long pid) {
  const std::string suffix = fmt::format(".partial-{}", pid);
  std::string stem = name;
  // Shorten by whole UTF-8 characters (never split a multi-byte sequence).
  while (1 + stem.size() + suffix.size() > kMaxFileName && !stem.empty()) {
    do {
      stem.pop_back();
    } while (!stem.empty() && (static_cast<unsigned char>(stem.back()) & 0xC0) == 0x80);
    if (!stem.empty() && (static_cast<unsigned char>(stem.back()) & 0x80)) stem.pop_back();
  }
  return "." + stem + suffix;
}

std::vector<fs::path> OutputDir::RemoveStaleStaging(const fs::path& parent) {
  std::vector<fs::path> removed;
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const long pid = StagingPid(name);
    if (pid == 0 || ProcessAlive(pid) || !fs::is_directory(it->path(), ec)) continue;
    if (!fs::exists(it->path() / kMarker, ec)) continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
    if (!rm) removed.push_back(it->path());
  }
  return removed;
}

OutputDir::OutputDir(fs::path final_dir) : final_dir_(std::move(final_dir)) {
  CheckNotFilesystemRoot(final_dir_);
  std::error_code ec;
  if (fs::exists(final_dir_, ec)) {
    if (!fs::is_directory(final_dir_, ec)) {
      throw std::runtime_error(
          fmt::format("--out {}: exists and is not a folder", final_dir_.string()));
    }
    if (!g_force && !fs::is_empty(final_dir_, ec)) {
      throw std::runtime_error(fmt::format(
          "--out {}: exists and is not empty (--force writes into it, replacing files of the "
          "same name)",
          final_dir_.string()));
    }
  }
  fs::path parent = final_dir_.parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("--out {}: cannot create {}: {}", final_dir_.string(), parent.string(),
                    ec.message()));
  }
  for (const auto& stale : RemoveStaleStaging(parent)) {
    std::fprintf(stderr, "wallflow: removed %s, the staging folder of a run that is gone\n",
                 stale.string().c_str());
  }
  work_dir_ = parent / StagingName(final_dir_.filename().string(), static_cast<long>(::getpid()));
  fs::remove_all(work_dir_, ec);
  fs::create_directory(work_dir_, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("--out {}: cannot create a folder: {}", final_dir_.string(), ec.message()));
  }
  std::ofstream(work_dir_ / kMarker).put('\n');
}

OutputDir::OutputDir(OutputDir&& other) noexcept
    : final_dir_(std::move(other.final_dir_)),
      work_dir_(std::move(other.work_dir_)),
      committed_(other.committed_) {
  other.committed_ = true;
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(work_dir_, ec);
  }
}

fs::path OutputDir::Path(const std::string& file_name) const { return work_dir_ / file_name; }

void OutputDir::Commit() {
  if (committed_) return;
  std::error_code ec;
  fs::remove(work_dir_ / kMarker, ec);
  const auto fail = [&](const std::error_code& e) {
    throw std::runtime_error(fmt::format("--out {}: cannot move outputs into place: {}",
                                         final_dir_.string(), e.message()));
  };
  if (!fs::exists(final_dir_, ec)) {
    fs::rename(work_dir_, final_dir_, ec);
    if (ec) fail(ec);
  } else {
    for (const auto& entry : fs::directory_iterator(work_dir_)) {
      const fs::path to = final_dir_ / entry.path().filename();
      if (fs::is_directory(to, ec) && !fs::is_directory(entry.path(), ec)) fs::remove_all(to, ec);
      if (fs::is_directory(entry.path(), ec)) fs::remove_all(to, ec);
      fs::rename(entry.path(), to, ec);
      if (ec) fail(ec);
    }
    fs::remove_all(work_dir_, ec);
  }
  work_dir_ = final_dir_;
  committed_ = true;
}

}  // namespace wallflow::loop
