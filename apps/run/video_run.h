#pragma once
/// \file
/// `wallflow video` as a library: a recorded video, its camera model and a gyro
/// log -> per frame pair dense flow, derotation with the gyro integrated over
/// the frame interval, the circle of bearings in the body's horizontal plane
/// (bearings the camera does not see are missing flow: the Section 3 form),
/// and the 2D wall follower's command. Optionally the gyro-to-video time
/// offset is estimated from the clip itself.
///
/// Frames: C is the camera frame (FLU, vision/camera_model.h), B the body,
/// ray_B = R_BC ray_C. The gyro log's columns map into C by a GyroAxisMap.
/// Time: video frame k is at t_k (its presentation time); the gyro log sample
/// at log time t_log belongs to video time t_log - offset_s.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "apps/io/outputs.h"
#include "control/wall_controller_2d.h"
#include "vision/gyro_log.h"
#include "vision/panorama.h"
#include "vision/resampling.h"

namespace wallflow::loop {

/// The stored-axis map of the GoPro HERO5 Black's GYRO stream ("Gyroscope
/// (z,x,y)") into the camera frame C: c0 about z_C (yaw), c1 about x_C, c2 about
/// y_C. On data/gopro/karma.mp4 (gimballed: nearly all its rotation is yaw)
/// `--gyro-axes auto` ranks it second of the 24 proper signed permutations,
/// 0.1 % of explained flow behind "z,y,-x"; only the yaw column is pinned down
/// by that clip (docs/video.md).
inline constexpr const char* kGoProHero5GyroAxes = "z,x,y";

struct VideoConfig {
  std::string video;   ///< Video file (anything FFmpeg reads).
  std::string camera;  ///< Camera spec; its size must be the video's.
  Eigen::Matrix3d R_BC = Eigen::Matrix3d::Identity();
  std::string gyro;    ///< Gyro CSV (vision::GyroLog::ReadCsv).
  std::string gyro_axes = kGoProHero5GyroAxes;  ///< vision::GyroAxisMap::Parse.
  /// Log time minus video time (s); nullopt: estimate it (EstimateTimeOffset).
  std::optional<double> time_offset_s;
  /// Auto offset: search offsets within +-offset_search_s of offset_center_s,
  /// and only those at which the log covers every frame pair.
  double offset_center_s = 0.0;
  double offset_search_s = 1.0;
  std::string flow_method = "dis-fast";
  int flow_threads = 1;
  vision::CameraFlowParams camera_flow;
  vision::CircleResamplerParams circle{80, 0.0, 1, 1, 0.75, 0.5};
  control::WallLaw2DParams follower;  ///< The law's parameters (side, distance, gains).
  /// The controller's preset (control/wall_controller_2d.h), stepped over the clip with
  /// its wall estimator.
  control::ControllerPreset preset = control::ControllerPreset::kRobust;
  /// Pixel step of the grid on which the rotation of each frame pair is fitted.
  int rotation_grid_px = 12;
  std::int64_t max_frames = 0;  ///< Process at most this many frames (0: all).
  bool overlay = true;          ///< Write overlay.mp4.
  bool progress = true;         ///< Progress bar (on a terminal only).
};

/// A frame pair's least-squares rotation fit, with the translation's
/// direction eliminated. For a rigid scene and a body turning at w and moving
/// along v (C frame), a world point seen along unit ray r0 at the first frame
/// is seen along r1 with d = r1 - r0 ~ dt (r0 x w) + u, where the translational
/// part u lies in the plane of r0 and v whatever the depth. So across that
/// plane, along n = unit(r0 x v), only rotation moves the point:
/// n . d = dt (n x r0) . w. Over the grid's samples, with v fitted too
/// (alternating), J(w) = sum (n . d - dt (n x r0) . w)^2 = c - 2 b.w + w'Hw
/// (rad^2): w_fit = H^-1 b is the rotation the flow shows, J(0) = c the flow
/// energy only a rotation can explain, and J(w_gyro) / c what the gyro leaves
/// unexplained. Samples more than 3 median residuals off (moving objects, flow
/// errors) are dropped and the fit repeated. Linearised in w dt (second-order
/// terms ~ (w dt)^2, 3e-4 rad at 0.5 rad/s and 30 fps).
struct RotationFit {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double c = 0.0;
  std::size_t samples = 0;
  Eigen::Vector3d w_fit_C = Eigen::Vector3d::Zero();  ///< rad/s; zero if too few samples.
  Eigen::Vector3d v_dir_C = Eigen::Vector3d::UnitX();  ///< Fitted translation direction (unit, sign arbitrary).
  bool ok = false;                                    ///< At least 50 samples and H invertible.
  double J(const Eigen::Vector3d& w_C) const { return c - 2.0 * b.dot(w_C) + w_C.dot(H * w_C); }
};

/// Fits the rotation of one frame pair from its pixel flow (grid step step_px).
RotationFit FitRotation(const vision::CameraModel& camera, const vision::PixelFlow& flow, double dt_s,
                        int step_px);

/// The frame times and per-pair rotation fits the offset estimate works from.
struct OffsetProblem {
  std::vector<double> t0_s, t1_s;  ///< Video times of each pair.
  std::vector<RotationFit> fits;
};

/// Result of the offset search.
struct OffsetFit {
  double offset_s = 0.0;
  bool estimated = false;
  /// 1 - sum_k J_k(w_gyro) / sum_k J_k(0) at the offset: the fraction of the
  /// measured flow (squared, over fitted samples) the gyro's rotation explains.
  double explained_fraction = 0.0;
  double explained_fraction_zero_offset = 0.0;  ///< The same at offset 0 (NaN if not covered).
  double search_lo_s = 0.0, search_hi_s = 0.0;
  std::vector<std::pair<double, double>> curve;  ///< (offset_s, explained_fraction), coarse grid.
};

/// Maximises the agreement of the gyro (rates mapped into C) with the
/// measured rotations: minimises sum_k J_k(MeanRate(t0_k + d, t1_k + d)) over
/// offsets d in [center - half, center + half] where the log covers every
/// pair, on a 5 ms grid, then refines on 0.2 ms around the best. Throws
/// std::runtime_error naming the gyro file if no offset in the range covers
/// the video, std::invalid_argument if no pair has a rotation fit.
OffsetFit EstimateTimeOffset(const OffsetProblem& problem, const vision::GyroLog& gyro_C,
                             double center_s, double half_range_s);

/// What one frame pair gave.
struct VideoStep {
  double t_s = 0, dt_s = 0;          ///< Time of the second frame; interval.
  control::Command2D command;
  double valid_fraction = 0;         ///< Bearings measured.
  Eigen::Vector3d gyro_w_WB_B = Eigen::Vector3d::Zero();  ///< Mean gyro rate used (rad/s, B).
  Eigen::Vector3d flow_w_C = Eigen::Vector3d::Zero();     ///< Rotation the raw flow shows (rad/s, C).
  bool fit_ok = false;
  /// Rotation left after derotation, flow_w_C - gyro rate in C (rad/s).
  Eigen::Vector3d residual_w_C = Eigen::Vector3d::Zero();
};

/// A pair "turns" when the gyro's mean rate exceeds this (rad/s).
inline constexpr double kTurnRate_rad_per_s = 0.2;

struct VideoResult {
  std::vector<VideoStep> steps;
  OffsetFit offset;
  int width = 0, height = 0;
  double fps = 0.0;
  std::int64_t frames = 0;
  /// RMS over pairs with a fit of |flow_w_C| and |residual_w_C| (rad/s), and their ratio:
  /// how much derotation with the gyro reduced the rotational part of the flow.
  double rms_rotation_before_rad_per_s = 0.0, rms_rotation_after_rad_per_s = 0.0;
  double rotation_reduction_factor = 0.0;
  /// The same over the pairs where the gyro reads more than kTurnRate_rad_per_s.
  std::size_t turning_pairs = 0;
  double turning_rms_before_rad_per_s = 0.0, turning_rms_after_rad_per_s = 0.0;
  double turning_reduction_factor = 0.0;
  /// s minimising sum_k J_k(s w_gyro,k): how much more rotation the flow shows
  /// than the gyro. 1 when the camera model's angular scale is right; a focal
  /// length too long by x % shows as s ~ 1 - x/100 (near the optical axis).
  double flow_to_gyro_scale = 0.0;
  double wall_time_s = 0.0, flow_time_s = 0.0;
  double frames_per_s = 0.0;  ///< Frame pairs processed per second of wall time.
};

/// Runs the whole thing and writes commands.csv, summary.json and (if
/// config.overlay) overlay.mp4 into out. Throws std::invalid_argument or
/// std::runtime_error naming the file (and line) for a bad video, gyro CSV,
/// camera spec or option; nothing is committed then (the caller owns out).
VideoResult RunVideo(const VideoConfig& config, const OutputDir& out);

}  // namespace wallflow::loop
