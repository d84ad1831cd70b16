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
#include "vision/rotation_fit.h"
#include "vision/time_offset.h"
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

/// How the flow is derotated.
enum class Derotation {
  kGyro,        ///< With the gyro's rate at the offset.
  /// With the rotation the image underwent, from the stabiliser's per-frame
  /// orientations in the telemetry (io::ImageOrientationOf: CORI and IORI).
  kStabilised,
  kVision,      ///< With the rotation fitted to the pair's own flow (RotationFit), the gyro where no fit.
  /// kStabilised when the telemetry read for --gyro auto or --camera auto has
  /// CORI and IORI; else kVision when stabilisation is detected
  /// (VideoResult::stabilisation); else kGyro.
  kAuto,
};

/// Trust thresholds: below these summary.json flags the run and stderr warns.
inline constexpr double kMinExplainedFraction = 0.5;
inline constexpr double kMinFlowPairFraction = 0.5;
/// The flow-based stabilisation test needs this much gyro rotation (RMS, rad/s).
inline constexpr double kMinStabilisedGyroRotation_rad_per_s = 0.1;

struct VideoConfig {
  std::string video;   ///< Video file (anything FFmpeg reads).
  /// Camera spec (its size must be the video's), or "auto": a shipped
  /// calibration (data/cameras/) picked by the telemetry's camera model, the
  /// video's size and the stabilisation the file reports (PickCamera).
  std::string camera = "auto";
  Eigen::Matrix3d R_BC = Eigen::Matrix3d::Identity();
  /// true: when the telemetry read for the other auto options records gravity
  /// (io::ImageGravityOf), the body is the level frame of the image (LevelFrame
  /// of its mean gravity) and R_BC above is not used: the circle of bearings then
  /// lies in the world's horizontal plane, as the paper's does.
  bool level_from_gravity = true;
  /// Gyro CSV (vision::GyroLog::ReadCsv), or "auto": the GYRO stream of the
  /// video's own GPMF track (apps/io/telemetry.h).
  std::string gyro = "auto";
  /// vision::GyroAxisMap::Parse, "auto" (search the 24 maps), or empty: from
  /// the telemetry's ORIN/STNM for embedded gyro, kGoProHero5GyroAxes for a CSV.
  std::string gyro_axes;
  Derotation derotation = Derotation::kAuto;
  /// The rolling shutter's readout time of a frame (s, top row to bottom row,
  /// vision::RollingShutter), or nullopt (auto): with gyro derotation, the
  /// telemetry's SROT, else the camera file's frame_readout_s, else none;
  /// with the stabiliser's or the flow's rotation, none (a stabiliser re-times
  /// the rows it warps; the flow's own fit has no row timing). 0 turns it off.
  std::optional<double> rolling_shutter_s;
  /// Log time minus video time (s); nullopt: estimate it (EstimateTimeOffset).
  std::optional<double> time_offset_s;
  /// Auto offset: search offsets within +-offset_search_s of offset_center_s,
  /// and only those at which the log covers every frame pair.
  double offset_center_s = 0.0;
  double offset_search_s = 1.0;
  std::string flow_method = "dis-fast";
  int flow_threads = 1;
  /// Frame pairs whose flow is estimated concurrently, one estimator each, while
  /// this thread decodes (1 with flow_threads > 1: OpenCV's thread count is
  /// process-global). The output does not depend on it.
  int flow_workers = 2;
  vision::CameraFlowParams camera_flow;
  vision::CircleResamplerParams circle{80, 0.0, 1, 1, 0.75, 0.5};
  /// The law's parameters (side, gains, distance regulation). Regulation is off by
  /// default, as on the command line: a clip's speed is unknown, so mu_r = v / d is
  /// too (`--mu-ref` sets it).
  control::WallLaw2DParams follower = [] {
    control::WallLaw2DParams p;
    p.distance_control = false;
    return p;
  }();
  /// The controller's preset (control/wall_controller_2d.h), stepped over the clip with
  /// its wall estimator.
  control::ControllerPreset preset = control::ControllerPreset::kRobust;
  /// Pixel step of the grid on which the rotation of each frame pair is fitted.
  int rotation_grid_px = 12;
  std::int64_t max_frames = 0;  ///< Process at most this many frames (0: all).
  bool overlay = true;          ///< Write overlay.mp4.
  bool progress = true;         ///< Progress bar (on a terminal only).
};

/// The shipped camera spec ("kb:DATA/cameras/FILE.yaml") for a GoPro clip:
/// HERO5 Black Wide at 854x480 (firmware "HD5..." or model "HERO5"); MAX Wide
/// in HERO mode at 848x480, its HyperSmooth calibration when stabilised is
/// true. why receives the reason. Throws std::invalid_argument naming the
/// model and size when none fits. DATA is $WALLFLOW_DATA_DIR, else the
/// source tree's data/.
std::string PickCamera(const std::string& model, const std::string& firmware, bool stabilised, int width,
                       int height, std::string* why);

/// R_BC of the level body whose x axis is the camera's optical axis x_C
/// projected on the horizontal plane, z_B up = -down_C (unit, the direction of
/// gravity in C). Throws std::invalid_argument if down_C is not a direction or
/// the optical axis is within 1 degree of the vertical.
Eigen::Matrix3d LevelFrame(const Eigen::Vector3d& down_C);

/// What one frame pair gave.
struct VideoStep {
  double t_s = 0, dt_s = 0;          ///< Time of the second frame; interval.
  control::Command2D command;
  double valid_fraction = 0;         ///< Bearings measured.
  Eigen::Vector3d gyro_w_WB_B = Eigen::Vector3d::Zero();  ///< Mean gyro rate used (rad/s, B).
  Eigen::Vector3d flow_w_C = Eigen::Vector3d::Zero();     ///< Rotation the raw flow shows (rad/s, C).
  bool fit_ok = false;
  /// Rotation left after derotation, flow_w_C - the derotation's rate in C (rad/s).
  Eigen::Vector3d residual_w_C = Eigen::Vector3d::Zero();
  /// The derotated circle flow the controller stepped on (rad/s per bearing, NaN
  /// where not measured), written to circle.csv.
  std::vector<float> circle_rad_per_s;
};

/// A pair "turns" when the gyro's mean rate exceeds this (rad/s).
inline constexpr double kTurnRate_rad_per_s = 0.2;

struct VideoResult {
  std::vector<VideoStep> steps;
  vision::OffsetFit offset;
  std::string camera;       ///< The camera spec used.
  std::string gyro_axes;    ///< The axis map used.
  Eigen::Matrix3d R_BC = Eigen::Matrix3d::Identity();  ///< The body frame used.
  std::string body_frame;   ///< Where R_BC came from ("--" or the gravity's source).
  double gravity_spread_rad = 0.0;  ///< With a level body: ImageGravity::spread_rad.
  std::string derotation;   ///< "gyro", "stabilised" or "vision".
  /// With derotation "stabilised": the image orientation track used, its time
  /// offset (track time minus video time: minus the telemetry track's
  /// presentation start), the fraction of the flow's rotation it explains
  /// there (1 - sum J_k(w) / sum J_k(0), as OffsetFit::explained_fraction),
  /// the offset within +-1 frame interval where it explains most (a check of
  /// the timing, not used), and the pairs it did not cover (derotated with
  /// the gyro).
  struct ImageOrientation {
    std::string source;
    std::size_t samples = 0;
    double offset_s = 0.0, explained_fraction = 0.0, best_offset_s = 0.0, best_explained_fraction = 0.0;
    double flow_to_orientation_scale = 0.0;  ///< As flow_to_gyro_scale, for the orientation's rotation.
    std::size_t pairs_not_covered = 0;
  };
  std::optional<ImageOrientation> image_orientation;
  /// The rolling shutter the circle was derotated with: readout 0 when none,
  /// where the value came from (or why none), and the pairs whose gyro log did
  /// not cover their rows' spans (derotated as a global shutter).
  struct RollingShutter {
    double readout_s = 0.0;
    std::string source;
    std::size_t pairs_not_covered = 0;
  } rolling_shutter;
  /// Why stabilisation was detected ("telemetry EISE", "flow"), empty if not.
  std::string stabilisation;
  /// Video time span processed (the gyro log may cover less than the clip).
  double span_begin_s = 0.0, span_end_s = 0.0;
  std::size_t pairs_with_flow = 0;  ///< Pairs whose command had flow.
  std::vector<std::string> warnings;  ///< One line each; also in summary.json.
  int width = 0, height = 0;
  double fps = 0.0;
  std::int64_t frames = 0;
  /// RMS over pairs with a fit of |flow_w_C| and |residual_w_C| (rad/s), and their ratio:
  /// how much derotation with the gyro reduced the rotational part of the flow.
  double rms_rotation_before_rad_per_s = 0.0, rms_rotation_after_rad_per_s = 0.0;
  double rotation_reduction_factor = 0.0;
  /// Not measurable (NaN) with derotation "vision": the residual is then zero by construction.
  /// The same over the pairs where the gyro reads more than kTurnRate_rad_per_s.
  std::size_t turning_pairs = 0;
  double turning_rms_before_rad_per_s = 0.0, turning_rms_after_rad_per_s = 0.0;
  double turning_reduction_factor = 0.0;
  /// s minimising sum_k J_k(s w_gyro,k): how much more rotation the flow shows
  /// than the gyro. 1 when the camera model's angular scale is right; a focal
  /// length too long by x % shows as s ~ 1 - x/100 (near the optical axis).
  double flow_to_gyro_scale = 0.0;
  /// The same scale per camera axis (x_C forward: roll, y_C left: pitch, z_C up:
  /// yaw), s_i minimising sum_k J_k(diag(s) w_gyro,k); NaN on an axis the clip
  /// does not turn about (its part of sum_k diag(w) H diag(w) below 1e-6 of the
  /// largest). A focal length error scales pitch and yaw, not roll; a gyro
  /// scale error every axis.
  Eigen::Vector3d flow_to_gyro_scale_C = Eigen::Vector3d::Zero();
  double gyro_rotation_rms_rad_per_s = 0.0;  ///< RMS of the gyro's rate over pairs with a fit.
  /// Wall time of the run and of its stages (pass 1: decoding and flow, overlapped;
  /// the axis and offset search; pass 2: control and the overlay), and the flow's
  /// time summed over the workers (s).
  double wall_time_s = 0.0, flow_time_s = 0.0;
  double flow_pass_wall_s = 0.0, offset_search_wall_s = 0.0, control_pass_wall_s = 0.0;
  double frames_per_s = 0.0;  ///< Frame pairs processed per second of wall time.
};

/// Runs the whole thing and writes commands.csv, summary.json and (if
/// config.overlay) overlay.mp4 into out. Throws std::invalid_argument or
/// std::runtime_error naming the file (and line) for a bad video, gyro CSV,
/// camera spec or option; nothing is committed then (the caller owns out).
VideoResult RunVideo(const VideoConfig& config, const OutputDir& out);

}  // namespace wallflow::loop
