#pragma once
/// \file
/// `wallflow sense` as a library: one measurement of the circle flow at a pose
/// in a world, and what the wall controller makes of it.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "render/ideal_sensor.h"
#include "apps/io/outputs.h"
#include "apps/sim/rendered_sensor.h"
#include "control/wall_controller_2d.h"
#include "worlds/world.h"

namespace wallflow::loop {

struct SenseConfig {
  std::string world = "corner_room";
  Eigen::Vector3d p_WB{0, 0, 1};     ///< Body origin (m).
  double yaw_rad = 0, pitch_rad = 0, roll_rad = 0;  ///< R_WB = Rz(yaw) Ry(-pitch) Rx(roll).
  double speed_m_per_s = 1.0;        ///< Along +x_B.
  Eigen::Vector3d w_WB_B{0, 0, 0};   ///< Angular velocity (rad/s), body frame.
  std::string sensor = "ideal";        ///< ideal or rendered.
  render::IdealSensorParams sensor_params;     ///< bearings (both sensors), noise (ideal only).
  /// Rendered sensor (sensor == "rendered", or frames given): camera spec and
  /// flow method; circle.bearings is taken from sensor_params.bearings.
  RenderedSensorParams rendered;
  double dt_s = 0.05;                  ///< Time between the two frames (s, > 0).
  /// Two image files instead of a world (no rendering): flow between them,
  /// derotated with gyro_w_WB_B (rad/s, body frame), dt_s apart.
  std::vector<std::string> frames;
  Eigen::Vector3d gyro_w_WB_B{0, 0, 0};
  std::uint64_t seed = 1;
  control::WallLaw2DParams law;  ///< side, distance control, mu_r.
  /// The controller's preset: "paper", "robust" or "auto" (robust for the rendered
  /// sensor and frames, paper for the ideal one). One step from a fresh state: no
  /// believed wall yet.
  std::string preset = "auto";
};


/// What the rendered sensor (or the --frames path) saw, beside the ideal.
struct RenderedSense {
  control::CircleFlow measured{4};        ///< Estimated, derotated, resampled (rad/s).
  vision::PixelFlow pixel_flow;           ///< Estimated, not derotated (px per frame).
  cv::Mat frame0, frame1;                 ///< The two images (BGR or grey, 8 bit).
  Eigen::Vector3d gyro_w_WB_B{0, 0, 0};   ///< The rate used for derotation (rad/s).
  /// World mode only: RMS over bearings valid in both of (measured - ideal), over
  /// the mean |ideal| over the same bearings; NaN when no bearing is valid in both.
  double rms_fraction_vs_ideal = 0.0;
  std::size_t compared_bearings = 0;      ///< Bearings valid in both.
};

/// The preset a sense config resolves to (SenseConfig::preset).
control::ControllerPreset ResolvePreset(const SenseConfig& config);

struct SenseResult {
  /// The ideal sensor's measurement (world mode; empty flow in frames mode).
  render::IdealMeasurement measurement;
  std::optional<RenderedSense> rendered;  ///< Set for --sensor rendered and for frames.
  control::Command2D command;
  double clearance_m = 0;
  std::string world_name;
};

/// Throws std::invalid_argument on a bad config (non-finite values, unknown
/// sensor, preset, camera or flow method, image size not the camera's),
/// std::runtime_error on a world or an image file that does not load. With frames, no
/// world is loaded. The command is one step of the preset's WallController2D on the
/// measured flow, with the yaw rate the derotation used.
SenseResult Sense(const SenseConfig& config);

/// RMS of (measured - ideal) over bearings valid in both, over the mean |ideal|
/// there (NaN if none, or if the mean |ideal| is 0). *compared gets the count.
double RmsFractionVsIdeal(const control::CircleFlow& measured, const control::CircleFlow& ideal,
                          std::size_t* compared = nullptr);

/// circle.csv (alpha_rad,flow,valid: the measured flow for the rendered sensor)
/// and summary.json into `out`; with a rendered result also frame0.png,
/// frame1.png, flow.png and circle.png.
void WriteSenseOutputs(const SenseConfig& config, const SenseResult& result, const OutputDir& out);

}  // namespace wallflow::loop
