#pragma once
/// \file
/// The files every closed-loop run writes, 2D or 3D, into its OutputDir:
/// trajectory.csv (a header, then one row per logged step, streamed through a
/// temporary name and renamed into place when complete), summary.json (written
/// atomically, last), and the top view of the scene for map.png.

#include <chrono>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/io/outputs.h"
#include "render/mesh.h"
#include "render/scene.h"

namespace wallflow::loop {

/// Streams trajectory.csv and writes summary.json. Move-only.
class RunWriter {
 public:
  /// Opens `.trajectory.csv.partial` in `out` and writes `header` (one line, with
  /// its newline). Throws std::runtime_error naming the file if it cannot.
  RunWriter(const OutputDir& out, const std::string& header);

  /// Appends one row (with its newline); rows go to the file 64 KiB at a time.
  void AddRow(const std::string& row);
  /// Writes what is buffered and renames the file to trajectory.csv. Throws
  /// std::runtime_error naming the file on a failed write or rename.
  void CloseTrajectory();
  /// summary.json: `summary` indented by 2, then a newline, written atomically.
  void WriteSummary(const nlohmann::ordered_json& summary) const;

 private:
  const OutputDir* out_;
  std::filesystem::path partial_;
  std::ofstream file_;
  std::string buffer_;
};

/// The keys both summaries share, in this order: world, sensor, seed,
/// wall_time_s, interrupted.
void AddRunKeys(nlohmann::ordered_json& summary, const std::string& world, const std::string& sensor,
                std::uint64_t seed, double wall_time_s, bool interrupted);

/// Seconds of wall-clock time since t0.
double SecondsSince(std::chrono::steady_clock::time_point t0);

/// The scene cut at a height for a top view: its wall segments
/// (render::SliceAtHeight) and which of them are textureless.
struct TopView {
  std::vector<render::Segment2> walls;
  std::vector<bool> textureless;
};
TopView SliceTopView(const render::Scene& scene, double z_m);

}  // namespace wallflow::loop
