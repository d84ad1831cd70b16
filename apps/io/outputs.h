#pragma once
/// \file
/// Run outputs that a crash cannot leave half-written: an output folder that
/// appears only when complete, and files written to a temporary name and
/// renamed into place.

#include <filesystem>
#include <string>
#include <vector>

namespace wallflow::loop {

/// Writes `contents` to `path` via a temporary file in the same folder and a
/// rename, so readers see either the old file or the whole new one.
/// Throws std::runtime_error naming the path on failure.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& contents);

/// A fresh default output folder name: runs/<command>-YYYYmmdd-HHMMSS[-N],
/// not yet existing (relative to the working directory).
std::filesystem::path DefaultOutDir(const std::string& command);

/// Whether a command may write into an --out folder that exists and is not
/// empty (the --force flag of every command but bench). Off by default.
void SetForceOutputs(bool force);
bool ForceOutputs();

/// Throws std::runtime_error naming --out if `dir` is a filesystem root (after
/// resolving "..", symbolic links and the working directory: --out /tmp/..).
void CheckNotFilesystemRoot(const std::filesystem::path& dir);

/// The folder a run writes into. Files go into a hidden sibling staging folder
/// `.NAME.partial-PID` (NAME shortened if needed so that the staging name fits
/// the 255-byte file-name limit whenever NAME does) that Commit() moves into
/// place: renamed to `final_dir` if that does not exist, otherwise each file
/// renamed into it (replacing files of the same name). If the run is abandoned
/// (destructor without Commit) the staging folder is removed; a run that dies
/// without unwinding (a crash, SIGKILL) leaves it, and the next OutputDir in the
/// same parent folder removes staging folders whose process is gone (reported
/// on stderr). Nothing is ever written into final_dir before Commit. Move-only.
class OutputDir {
 public:
  /// Throws std::runtime_error if final_dir is a filesystem root, exists and is
  /// not a folder, exists and is not empty unless ForceOutputs(), or the
  /// staging folder cannot be created.
  explicit OutputDir(std::filesystem::path final_dir);
  ~OutputDir();
  OutputDir(OutputDir&&) noexcept;
  OutputDir& operator=(OutputDir&&) = delete;
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  /// Where to write a file now (inside the staging folder until Commit).
  std::filesystem::path Path(const std::string& file_name) const;
  /// The folder the outputs end up in.
  const std::filesystem::path& final_dir() const { return final_dir_; }
  /// Moves the staged outputs into place. Throws std::runtime_error on failure.
  void Commit();

  /// The staging folder's name for final name `name` and process `pid`.
  static std::string StagingName(const std::string& name, long pid);
  /// Removes the staging folders in `parent` whose process is no longer alive;
  /// returns their paths.
  static std::vector<std::filesystem::path> RemoveStaleStaging(const std::filesystem::path& parent);

 private:
  std::filesystem::path final_dir_;
  std::filesystem::path work_dir_;
  bool committed_ = false;
};

}  // namespace wallflow::loop
