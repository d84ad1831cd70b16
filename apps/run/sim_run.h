#pragma once
/// \file
/// A whole `wallflow sim` run: load the world, fly the closed loop, and write
/// trajectory.csv, summary.json and map.png atomically into an output folder.

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/sim/closed_loop.h"
#include "worlds/world.h"

namespace wallflow::loop {

struct SimRunOptions {
  std::filesystem::path out_dir;     ///< Created only when the run starts (see OutputDir).
  bool progress = false;             ///< Draw a progress bar on stderr.
  std::int64_t log_every = 1;        ///< Write every n-th step to trajectory.csv (>= 1).
  bool write_map = true;
  /// video.mp4 (apps/io/sim_video.h): one frame per step, or every n-th step
  /// so that the video holds at most max_video_frames frames.
  bool write_video = false;
  std::int64_t max_video_frames = 2400;
  /// Polled every step; true stops the run cleanly ("interrupted": true).
  std::function<bool()> should_stop;
};

/// The nearest-wall query of render/scene.h (the truth columns of trajectory.csv).
using render::NearestWall;
using render::WallGeometry;

/// The configuration as JSON (SI units, the names of the options).
nlohmann::ordered_json SimConfigJson(const SimConfig& config);

/// The header row of trajectory.csv.
std::string TrajectoryHeader();
/// One row of trajectory.csv: fixed precision, so identical runs give identical bytes.
/// `wall` (the nearest wall at the row's pose) and `speed_m_per_s` give the true
/// columns mu_true = speed / clearance and theta_true (NaN when unknown).
std::string TrajectoryRow(const StepRecord& rec, const WallGeometry& wall = {},
                          double speed_m_per_s = 0.0);

/// Runs the loop to config.duration_s (or until should_stop) and writes the
/// outputs. Throws (before creating anything) on a bad config, an unknown or
/// unreadable world, or a start pose inside a wall. Returns summary.json's content.
nlohmann::ordered_json RunSim(const SimConfig& config, const SimRunOptions& options);

/// The same with an already loaded world (tests, benchmarks).
nlohmann::ordered_json RunSim(const worlds::World& world, const SimConfig& config,
                              const SimRunOptions& options);

}  // namespace wallflow::loop
