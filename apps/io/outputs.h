#pragma once
/// \file
/// Run outputs that a crash cannot leave half-written: an output folder that
/// appears only when complete, and files written to a temporary name and
/// renamed into place.

#include <filesystem>
#include <string>

namespace wallflow::loop {

/// Writes `contents` to `path` via a temporary file in the same folder and a
/// rename, so readers see either the old file or the whole new one.
/// Throws std::runtime_error naming the path on failure.
void WriteFileAtomic(const std::filesystem::path& path, const std::string& contents);

/// A fresh default output folder name: runs/<command>-YYYYmmdd-HHMMSS[-N],
/// not yet existing (relative to the working directory).
std::filesystem::path DefaultOutDir(const std::string& command);

/// The folder a run writes into. When `final_dir` does not exist yet, files go
/// into a hidden sibling staging folder that Commit() renames to `final_dir`;
/// if the run is abandoned (destructor without Commit), the staging folder is
/// removed, so no partial output folder is ever left behind. When `final_dir`
/// already exists (and is a folder), files are written into it directly, each
/// one atomically. Move-only.
class OutputDir {
 public:
  /// Throws std::runtime_error if final_dir exists and is not a folder, or the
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
  /// Moves the staging folder into place. Throws std::runtime_error on failure.
  void Commit();

 private:
  std::filesystem::path final_dir_;
  std::filesystem::path work_dir_;
  bool staged_ = false;
  bool committed_ = false;
};

}  // namespace wallflow::loop
