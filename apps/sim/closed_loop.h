#pragma once
/// \file
/// The 2D closed loop of the paper's simulator: a unicycle flying level at a
/// fixed height through a world, the ideal circle-flow sensor, and the
/// wide-field wall follower, stepped at a fixed control rate.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "render/ideal_sensor.h"
#include "vision/flow_sensor.h"
#include "apps/sim/rendered_sensor.h"
#include "control/unicycle.h"
#include "control/wall_controller_2d.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace wallflow::loop {

using vision::FlowSensor2D;
using vision::StageTimes;

/// Everything a 2D run is a function of (with the world). SI units.
struct SimConfig {
  std::string world = "corner_room";        ///< Built-in name or file path.
  std::size_t max_triangles = 0;            ///< Of the world; 0: kMaxWorldTriangles.
  std::optional<Eigen::Vector3d> start;     ///< (x_W m, y_W m, yaw rad); default: the world's start.
  double height_m = 1.0;                    ///< Flight height z_W.
  double duration_s = 60.0;                 ///< Simulated time.
  std::uint64_t seed = 1;                   ///< Seeds the flow noise (std::mt19937_64).
  double speed_m_per_s = 0.5;               ///< Forward speed v along +x_B.
  double rate_hz = 20.0;                    ///< Control rate; dt = 1 / rate.
  double distance_m = 1.0;                  ///< Desired wall distance: mu_r = speed / distance.
  double gain_k_s = 1.0;                    ///< k of theta_r = arctan(k (mu_r - mu)).
  bool distance_control = true;             ///< false: theta_r = 0 or pi only.
  control::WallSide side = control::WallSide::kAuto;
  std::size_t bearings = 80;                ///< N, multiple of 4.
  double flow_noise_rad_per_s = 0.0;        ///< Gaussian sigma, absolute.
  double flow_noise_rel = 0.0;              ///< Gaussian sigma as a fraction of mean |flow|.
  double radius_m = 0.2;                    ///< Vehicle disc radius for collisions.
  double steering_gain = 2.0;               ///< yaw rate = steering_gain * q (1/s; the paper: 1).
  double max_yaw_rate_rad_per_s = 0.0;      ///< 0: unlimited.
  std::string sensor = "ideal";             ///< "ideal" (exact flow) or "rendered" (camera + flow).
  /// Missing-flow handling. true: samples without measured flow (textureless
  /// surfaces, invalid estimates) are masked and the controller uses the
  /// Section 3 form and its missing-flow policy; false: they are fed to the
  /// controller as measured zeros and the policy is off (the controller unaware of
  /// the mask, for comparison).
  bool missing_flow = true;
  /// The controller's preset (control::ControllerPreset): "paper", "robust", or "auto"
  /// (paper for the ideal sensor, robust for the rendered one).
  std::string preset = "auto";
  /// Expert overrides of the preset's estimator and policy parameters, each named as
  /// its field (control::MissingFlowPolicy2DParams, control::WallEstimator2DParams);
  /// unset: the preset's. Ignored with missing_flow off.
  std::optional<control::AntipodePolicy> antipode_policy;
  std::optional<bool> limit_mu_drop;
  std::optional<bool> lambda_on_regulated_mu;
  std::optional<double> far_fit_ratio;
  std::optional<double> side_hold_coverage;
  std::optional<double> side_switch_ratio;
  std::optional<double> gap_fill_max_deg;
  std::optional<double> gap_fill_edge_deg;
  std::optional<double> gap_fill_skip_deg;
  std::optional<double> gap_fill_max_gain;
  std::optional<control::NoDataAction> no_data;
  std::optional<bool> belief_filter;
  std::optional<double> belief_min_coverage;
  /// The looming reflex (control/looming_reflex_2d.h); unset: the preset's (off).
  std::optional<bool> looming_reflex;
  // The rendered sensor only (docs/closed-loop.md gives the reasons for the defaults).
  std::string camera = "cylinder:360x48:60";  ///< vision/camera_model.h spec.
  std::string flow_method = "dis-fast";       ///< vision::FlowMethodNames().
  int flow_threads = 1;                       ///< OpenCV threads of the flow estimator (>= 1).
  double image_noise_grey_levels = 0.0;       ///< Gaussian noise on each frame, 8-bit levels.
  double gyro_noise_rad_per_s = 0.0;          ///< Gyro white noise per axis and reading.
  Eigen::Vector3d gyro_bias_rad_per_s{0, 0, 0};  ///< Constant gyro bias (body frame).
};

/// Throws std::invalid_argument naming the option for any value out of range
/// (non-finite, zero/negative speed, rate, duration, distance, radius; a
/// bearing count not a multiple of 4; an unknown sensor).
void ValidateSimConfig(const SimConfig& config);

/// The world-frame state and what happened in one completed control step.
struct StepRecord {
  std::int64_t step = 0;          ///< 1-based index of the completed step.
  double t_s = 0.0;               ///< Time at the end of the step.
  Eigen::Vector3d p_WB{0, 0, 0};  ///< Body origin at t_s (after any bounce).
  double yaw_rad = 0.0;           ///< Heading at t_s, in [-pi, pi).
  control::Command2D command{};   ///< The command applied during the step.
  double clearance_m = 0.0;       ///< Clearance at t_s before any bounce.
  bool collision = false;         ///< The disc touched a wall during this step.
  double valid_fraction = 1.0;    ///< Of the measurement the command came from.
  control::WallBelief2D belief{};  ///< The belief the command was computed with.
};

/// The loop, as a library. Collision policy: a step ending with clearance <
/// radius counts as a contact; the vehicle then bounces (its heading is mirrored
/// about the wall normal, estimated from the clearance gradient, and it is
/// pushed back out to the radius) and the run goes on. The simulated gyro reports
/// the step's mean yaw rate, the bounce's rotation included: the rendered sensor
/// derotates the next frame pair with it and the controller's estimator
/// dead-reckons with it (the rendered sensor's reading, noise and bias included). `collisions` counts
/// contact events (steps in contact whose previous step was not).
/// Deterministic: a function of world, config and seed. Holds the scene; move-only.
class ClosedLoop2D {
 public:
  /// Throws std::invalid_argument for a bad config or a start pose whose disc
  /// overlaps a wall (naming the pose and the clearance found).
  ClosedLoop2D(const worlds::World& world, const SimConfig& config);
  ClosedLoop2D(ClosedLoop2D&&) noexcept;
  ~ClosedLoop2D();

  /// Advances one control step and returns what happened.
  StepRecord Step();

  const SimConfig& config() const { return config_; }
  const render::Scene& scene() const;
  double dt_s() const { return dt_s_; }
  std::int64_t steps_total() const;  ///< round(duration * rate).
  std::int64_t steps_done() const { return step_; }
  std::int64_t collisions() const { return collisions_; }
  std::int64_t contact_steps() const { return contact_steps_; }
  Eigen::Vector3d start_pose() const { return start_; }  ///< (x, y, yaw).
  double start_clearance_m() const { return start_clearance_m_; }
  /// The last measurement fed to the controller (after the missing-flow policy).
  const control::CircleFlow& last_flow() const;
  /// The rendered sensor's last measurement (frames, pixel flow, gyro); null
  /// for the ideal sensor or before the first step.
  const RenderedMeasurement* last_rendered() const;
  /// The rendered sensor (null for the ideal one).
  const RenderedSensor2D* rendered_sensor() const;
  /// Time spent per stage so far.
  const StageTimes& stage_times() const;

 private:
  /// Pushes the disc out of the wall it overlaps, its heading mirrored about the wall's
  /// normal; returns the rotation (rad, in [-pi, pi)).
  double Bounce();

  struct Impl;
  std::unique_ptr<Impl> impl_;
  SimConfig config_;
  double dt_s_ = 0.05;
  Eigen::Vector3d start_{0, 0, 0};
  double start_clearance_m_ = 0.0;
  control::UnicycleState state_{};
  std::int64_t step_ = 0;
  std::int64_t collisions_ = 0;
  std::int64_t contact_steps_ = 0;
  bool in_contact_ = false;
};

/// The preset a config resolves to (SimConfig::preset; "auto" by the sensor).
control::ControllerPreset ResolvePreset(const SimConfig& config);

/// The controller parameters a config resolves to, in one place: the preset's, the
/// law's from the config (side, distance, gains), then the overrides; with missing_flow
/// off the estimator and the policy at their defaults (off).
control::WallController2DParams ControllerParams(const SimConfig& config);

/// The resolved controller (ControllerParams) into a run's config JSON: "preset" and
/// each estimator and policy parameter under its field name.
void AddControllerJson(const SimConfig& config, nlohmann::ordered_json& j);

/// "both", "one-sided", "believed".
std::string AntipodePolicyName(control::AntipodePolicy policy);
/// Parses "both" or "believed"; throws std::invalid_argument naming `option`.
control::AntipodePolicy ParseAntipodePolicy(const std::string& text, const std::string& option);

/// "straight", "belief".
std::string NoDataActionName(control::NoDataAction action);
/// Parses "straight", "belief"; throws std::invalid_argument naming `option`.
control::NoDataAction ParseNoDataAction(const std::string& text, const std::string& option);

/// "left", "right", "auto".
std::string WallSideName(control::WallSide side);
/// Parses "left", "right", "auto"; throws std::invalid_argument naming `option`.
control::WallSide ParseWallSide(const std::string& text, const std::string& option);

}  // namespace wallflow::loop
