#include "apps/sim/closed_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <fmt/format.h>
#include <stdexcept>
#include <utility>

#include "control/frames.h"

namespace wallflow::loop {
namespace {

void RequireFinite(double v, const char* option) {
  if (!std::isfinite(v)) throw std::invalid_argument(fmt::format("{}: must be finite, got {}", option, v));
}
void RequirePositive(double v, const char* option) {
  RequireFinite(v, option);
  if (!(v > 0.0)) throw std::invalid_argument(fmt::format("{}: must be > 0, got {}", option, v));
}
void RequireNonNegative(double v, const char* option) {
  RequireFinite(v, option);
  if (!(v >= 0.0)) throw std::invalid_argument(fmt::format("{}: must be >= 0, got {}", option, v));
}

Eigen::Matrix3d YawRotation(double yaw_rad) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Eigen::Matrix3d R_WB;
  R_WB << c, -s, 0, s, c, 0, 0, 0, 1;
  return R_WB;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

class IdealFlowSensor final : public FlowSensor2D {
 public:
  IdealFlowSensor(const render::Scene& scene, const SimConfig& c, StageTimes* times)
      : sensor_(scene, render::IdealSensorParams{c.bearings, c.flow_noise_rad_per_s, c.flow_noise_rel}),
        rng_(c.seed),
        times_(times) {}

  const control::CircleFlow& Measure(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                                     const Eigen::Vector3d& v_WB_B, const Eigen::Vector3d&,
                                     double) override {
    const auto t0 = std::chrono::steady_clock::now();
    m_ = sensor_.Measure(R_WB, p_WB, v_WB_B, rng_);
    nearest_m_ = std::numeric_limits<double>::infinity();
    for (float r : m_.ranges_m) nearest_m_ = std::min(nearest_m_, static_cast<double>(r));
    times_->ideal_ms += MsSince(t0);
    return m_.flow;
  }
  double nearest_seen_m() const override { return nearest_m_; }

 private:
  render::IdealSensor2D sensor_;
  std::mt19937_64 rng_;
  StageTimes* times_;
  render::IdealMeasurement m_;
  double nearest_m_ = std::numeric_limits<double>::infinity();
};

RenderedSensorParams MakeRenderedParams(const SimConfig& c) {
  RenderedSensorParams p;
  p.camera = c.camera;
  p.flow_method = c.flow_method;
  p.flow_threads = c.flow_threads;
  p.circle.bearings = c.bearings;
  p.image_noise_grey_levels = c.image_noise_grey_levels;
  p.gyro_noise_rad_per_s = c.gyro_noise_rad_per_s;
  p.gyro_bias_rad_per_s = c.gyro_bias_rad_per_s;
  p.seed = c.seed;
  return p;
}

class RenderedFlowSensor final : public FlowSensor2D {
 public:
  RenderedFlowSensor(const render::Scene& scene, const SimConfig& c, StageTimes* times)
      : sensor_(scene, MakeRenderedParams(c)), times_(times), empty_(c.bearings) {
    std::fill(empty_.valid.begin(), empty_.valid.end(), std::uint8_t{0});
  }

  /// Renders the frame the camera took one step before X_WB, flying straight
  /// at v_WB_B, so that the first Measure has a previous frame.
  void Prime(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& v_WB_B, double dt_s) {
    Eigen::Isometry3d X_prev = X_WB;
    X_prev.translation() -= X_WB.linear() * v_WB_B * dt_s;
    (void)sensor_.Step(X_prev, Eigen::Vector3d::Zero(), dt_s);
  }

  const control::CircleFlow& Measure(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                                     const Eigen::Vector3d&, const Eigen::Vector3d& w_WB_B,
                                     double dt_s) override {
    Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
    X_WB.linear() = R_WB;
    X_WB.translation() = p_WB;
    m_ = sensor_.Step(X_WB, w_WB_B, dt_s);
    if (!m_) {
      nearest_m_ = std::numeric_limits<double>::infinity();
      return empty_;
    }
    times_->render_ms += m_->render_ms;
    times_->flow_ms += m_->flow_ms;
    times_->resample_ms += m_->resample_ms;
    double lo = 0, hi = 0;
    cv::minMaxLoc(m_->frame1.depth_m, &lo, &hi);
    nearest_m_ = std::isfinite(lo) ? lo : std::numeric_limits<double>::infinity();
    return m_->flow;
  }
  double nearest_seen_m() const override { return nearest_m_; }

  const RenderedSensor2D& sensor() const { return sensor_; }
  const RenderedMeasurement* last() const { return m_ ? &*m_ : nullptr; }

 private:
  RenderedSensor2D sensor_;
  StageTimes* times_;
  control::CircleFlow empty_;
  std::optional<RenderedMeasurement> m_;
  double nearest_m_ = std::numeric_limits<double>::infinity();
};

}  // namespace

std::string NoDataActionName(control::NoDataAction action) {
  return action == control::NoDataAction::kBelievedWall ? "belief" : "straight";
}

control::NoDataAction ParseNoDataAction(const std::string& text, const std::string& option) {
  if (text == "straight") return control::NoDataAction::kStraight;
  if (text == "belief") return control::NoDataAction::kBelievedWall;
  throw std::invalid_argument(
      fmt::format("{}: expected straight or belief, got '{}'", option, text));
}

std::string AntipodePolicyName(control::AntipodePolicy policy) {
  switch (policy) {
    case control::AntipodePolicy::kRequireBoth: return "both";
    case control::AntipodePolicy::kOneSided: return "one-sided";
    case control::AntipodePolicy::kBelievedWall: return "believed";
  }
  return "both";
}

control::AntipodePolicy ParseAntipodePolicy(const std::string& text, const std::string& option) {
  if (text == "both") return control::AntipodePolicy::kRequireBoth;
  if (text == "believed") return control::AntipodePolicy::kBelievedWall;
  throw std::invalid_argument(
      fmt::format("{}: expected both or believed, got '{}'", option, text));
}

std::string WallSideName(control::WallSide side) {
  switch (side) {
    case control::WallSide::kLeft: return "left";
    case control::WallSide::kRight: return "right";
    case control::WallSide::kAuto: return "auto";
  }
  return "auto";
}

control::WallSide ParseWallSide(const std::string& text, const std::string& option) {
  if (text == "left") return control::WallSide::kLeft;
  if (text == "right") return control::WallSide::kRight;
  if (text == "auto") return control::WallSide::kAuto;
  throw std::invalid_argument(
      fmt::format("{}: expected left, right or auto, got '{}'", option, text));
}

control::ControllerPreset ResolvePreset(const SimConfig& c) {
  if (c.preset == "auto") {
    return c.sensor == "rendered" ? control::ControllerPreset::kRobust
                                  : control::ControllerPreset::kPaper;
  }
  return control::ParseControllerPreset(c.preset, "--preset");
}

control::WallController2DParams ControllerParams(const SimConfig& c) {
  control::WallLaw2DParams law;
  law.side = c.side;
  law.distance_control = c.distance_control;
  law.mu_ref_per_s = c.speed_m_per_s / c.distance_m;
  law.gain_k_s = c.gain_k_s;
  law.steering_gain = c.steering_gain;
  if (c.max_yaw_rate_rad_per_s > 0.0) law.max_yaw_rate_rad_per_s = c.max_yaw_rate_rad_per_s;
  control::WallController2DParams p = control::PresetParams(ResolvePreset(c), law);
  p.reflex.enabled = c.looming_reflex.value_or(p.reflex.enabled);
  if (!c.missing_flow) {  // Every sample is fed as measured: nothing for the policy to do.
    p.policy = {};
    p.estimator = {};
    return p;
  }
  control::MissingFlowPolicy2DParams& f = p.policy;
  f.antipode_policy = c.antipode_policy.value_or(f.antipode_policy);
  f.limit_mu_drop = c.limit_mu_drop.value_or(f.limit_mu_drop);
  f.lambda_on_regulated_mu = c.lambda_on_regulated_mu.value_or(f.lambda_on_regulated_mu);
  f.far_fit_ratio = c.far_fit_ratio.value_or(f.far_fit_ratio);
  f.side_hold_coverage = c.side_hold_coverage.value_or(f.side_hold_coverage);
  f.side_switch_ratio = c.side_switch_ratio.value_or(f.side_switch_ratio);
  f.no_data = c.no_data.value_or(f.no_data);
  f.gap_fill_max_deg = c.gap_fill_max_deg.value_or(f.gap_fill_max_deg);
  f.gap_fill_edge_deg = c.gap_fill_edge_deg.value_or(f.gap_fill_edge_deg);
  f.gap_fill_skip_deg = c.gap_fill_skip_deg.value_or(f.gap_fill_skip_deg);
  f.gap_fill_max_gain = c.gap_fill_max_gain.value_or(f.gap_fill_max_gain);
  control::WallEstimator2DParams& e = p.estimator;
  e.belief_filter = c.belief_filter.value_or(e.belief_filter);
  e.belief_min_coverage = c.belief_min_coverage.value_or(e.belief_min_coverage);
  return p;
}

void AddControllerJson(const SimConfig& c, nlohmann::ordered_json& j) {
  const control::WallController2DParams p = ControllerParams(c);
  j["preset"] = control::ControllerPresetName(ResolvePreset(c));
  j["antipode_policy"] = AntipodePolicyName(p.policy.antipode_policy);
  j["limit_mu_drop"] = p.policy.limit_mu_drop;
  j["lambda_on_regulated_mu"] = p.policy.lambda_on_regulated_mu;
  j["far_fit_ratio"] = p.policy.far_fit_ratio;
  j["side_hold_coverage"] = p.policy.side_hold_coverage;
  j["side_switch_ratio"] = p.policy.side_switch_ratio;
  j["no_data"] = NoDataActionName(p.policy.no_data);
  j["gap_fill_max_deg"] = p.policy.gap_fill_max_deg;
  j["gap_fill_edge_deg"] = p.policy.gap_fill_edge_deg;
  j["gap_fill_skip_deg"] = p.policy.gap_fill_skip_deg;
  j["gap_fill_max_gain"] = p.policy.gap_fill_max_gain;
  j["belief_filter"] = p.estimator.belief_filter;
  j["belief_min_coverage"] = p.estimator.belief_min_coverage;
  j["looming_reflex"] = p.reflex.enabled;
}

void ValidateSimConfig(const SimConfig& c) {
  ResolvePreset(c);  // Throws naming --preset.
  for (const auto& [value, option] : {std::pair{c.far_fit_ratio, "--far-fit-ratio"},
                                      std::pair{c.side_hold_coverage, "--side-hold-coverage"},
                                      std::pair{c.belief_min_coverage, "--belief-min-coverage"}}) {
    if (!value) continue;
    RequireNonNegative(*value, option);
    if (*value > 1.0) {
      throw std::invalid_argument(fmt::format("{}: must be in [0, 1], got {}", option, *value));
    }
  }
  if (c.side_switch_ratio && !(*c.side_switch_ratio > 0.0 && *c.side_switch_ratio <= 1.0)) {
    throw std::invalid_argument(
        fmt::format("--side-switch-ratio: must be in (0, 1], got {}", *c.side_switch_ratio));
  }
  if (c.gap_fill_max_deg && !(*c.gap_fill_max_deg >= 0.0 && *c.gap_fill_max_deg < 180.0)) {
    throw std::invalid_argument(
        fmt::format("--gap-fill: must be in [0, 180) degrees, got {}", *c.gap_fill_max_deg));
  }
  if (c.gap_fill_edge_deg && !(*c.gap_fill_edge_deg > 0.0 && *c.gap_fill_edge_deg <= 90.0)) {
    throw std::invalid_argument(fmt::format("--gap-fill-edge: must be in (0, 90] degrees, got {}",
                                            *c.gap_fill_edge_deg));
  }
  if (c.gap_fill_skip_deg && !(*c.gap_fill_skip_deg >= 0.0 && *c.gap_fill_skip_deg <= 90.0)) {
    throw std::invalid_argument(fmt::format("--gap-fill-skip: must be in [0, 90] degrees, got {}",
                                            *c.gap_fill_skip_deg));
  }
  if (c.gap_fill_max_gain) RequireNonNegative(*c.gap_fill_max_gain, "--gap-fill-gain");
  if (c.sensor != "ideal" && c.sensor != "rendered") {
    throw std::invalid_argument(
        fmt::format("--sensor: expected ideal or rendered, got '{}'", c.sensor));
  }
  if (c.sensor == "rendered") {
    if (c.flow_noise_rad_per_s > 0.0 || c.flow_noise_rel > 0.0) {
      throw std::invalid_argument(
          "--flow-noise/--flow-noise-rel: the ideal sensor's noise; the rendered sensor takes "
          "--image-noise and --gyro-noise");
    }
    vision::CameraModel::Parse(c.camera);  // Throws naming the spec.
  }
  if (c.flow_threads < 1) {
    throw std::invalid_argument(fmt::format("--flow-threads: must be >= 1, got {}", c.flow_threads));
  }
  RequireNonNegative(c.image_noise_grey_levels, "--image-noise");
  RequireNonNegative(c.gyro_noise_rad_per_s, "--gyro-noise");
  for (int i = 0; i < 3; ++i) RequireFinite(c.gyro_bias_rad_per_s[i], "--gyro-bias");
  if (c.start) {
    for (int i = 0; i < 3; ++i) RequireFinite((*c.start)[i], "--start");
  }
  RequireFinite(c.height_m, "--height");
  RequirePositive(c.duration_s, "--duration");
  RequirePositive(c.speed_m_per_s, "--speed");
  RequirePositive(c.rate_hz, "--rate");
  RequirePositive(c.distance_m, "--distance");
  RequirePositive(c.gain_k_s, "--gain");
  RequirePositive(c.radius_m, "--radius");
  RequirePositive(c.steering_gain, "--steering-gain");
  RequireNonNegative(c.max_yaw_rate_rad_per_s, "--max-yaw-rate");
  RequireNonNegative(c.flow_noise_rad_per_s, "--flow-noise");
  RequireNonNegative(c.flow_noise_rel, "--flow-noise-rel");
  if (c.flow_noise_rad_per_s > 0.0 && c.flow_noise_rel > 0.0) {
    throw std::invalid_argument("--flow-noise and --flow-noise-rel exclude each other");
  }
  if (c.bearings == 0 || c.bearings % 4 != 0) {
    throw std::invalid_argument(
        fmt::format("--bearings: must be a positive multiple of 4, got {}", c.bearings));
  }
  if (c.duration_s * c.rate_hz > 1e10) {
    throw std::invalid_argument(fmt::format(
        "--duration: {} s at {} Hz is more than 1e10 steps", c.duration_s, c.rate_hz));
  }
}

struct ClosedLoop2D::Impl {
  Impl(const worlds::World& world, const SimConfig& c)
      : scene(world.meshes, world.materials),
        controller(ControllerParams(c)),
        unicycle(c.speed_m_per_s),
        fed(c.bearings) {
    if (c.sensor == "rendered") {
      auto r = std::make_unique<RenderedFlowSensor>(scene, c, &times);
      rendered = r.get();
      sensor = std::move(r);
    } else {
      sensor = std::make_unique<IdealFlowSensor>(scene, c, &times);
    }
  }

  /// Copies a measurement into `fed`, invalid samples as measured zeros when
  /// missing_flow is off.
  const control::CircleFlow& Feed(const control::CircleFlow& measured, bool missing_flow);

  /// Distance from the vehicle's centre to the nearest surface (m); +inf if
  /// nothing lies within max_radius_m (a bound that only speeds up the query).
  double Clearance(const Eigen::Vector2d& p_W, double height_m,
                   double max_radius_m = std::numeric_limits<double>::infinity()) const {
    return scene.Clearance(Eigen::Vector3d(p_W.x(), p_W.y(), height_m), max_radius_m);
  }

  render::Scene scene;
  StageTimes times;
  std::unique_ptr<FlowSensor2D> sensor;
  RenderedFlowSensor* rendered = nullptr;  ///< sensor, when it is the rendered one.
  control::WallController2D controller;
  control::Unicycle unicycle;
  control::CircleFlow fed;  ///< What the controller got (after the missing-flow policy).
  /// The true mean yaw rate over the last step (its command, and a bounce's rotation).
  double yaw_rate_rad_per_s = 0.0;
};

ClosedLoop2D::ClosedLoop2D(const worlds::World& world, const SimConfig& config)
    : config_(config) {
  ValidateSimConfig(config_);
  impl_ = std::make_unique<Impl>(world, config_);
  dt_s_ = 1.0 / config_.rate_hz;
  if (config_.start) {
    start_ = *config_.start;
  } else {
    start_ = Eigen::Vector3d(world.start.p_WB.x(), world.start.p_WB.y(), world.start.yaw_rad);
  }
  start_.z() = WrapPi(start_.z());
  state_.p_W = start_.head<2>();
  state_.yaw_rad = start_.z();
  start_clearance_m_ = impl_->Clearance(state_.p_W, config_.height_m);
  if (!(start_clearance_m_ >= config_.radius_m)) {
    throw std::invalid_argument(fmt::format(
        "--start {:.3f},{:.3f},{:.4f}: the vehicle (radius {} m) overlaps a wall at height {} m "
        "(clearance {:.3f} m)",
        start_.x(), start_.y(), start_.z(), config_.radius_m, config_.height_m,
        start_clearance_m_));
  }
  if (impl_->rendered) {
    impl_->rendered->Prime(render::BodyPose(Eigen::Vector3d(state_.p_W.x(), state_.p_W.y(),
                                                            config_.height_m),
                                            state_.yaw_rad),
                           Eigen::Vector3d(config_.speed_m_per_s, 0.0, 0.0), dt_s_);
  }
}

ClosedLoop2D::ClosedLoop2D(ClosedLoop2D&&) noexcept = default;
ClosedLoop2D::~ClosedLoop2D() = default;

const render::Scene& ClosedLoop2D::scene() const { return impl_->scene; }
const control::CircleFlow& ClosedLoop2D::last_flow() const { return impl_->fed; }
const RenderedMeasurement* ClosedLoop2D::last_rendered() const {
  return impl_->rendered ? impl_->rendered->last() : nullptr;
}
const RenderedSensor2D* ClosedLoop2D::rendered_sensor() const {
  return impl_->rendered ? &impl_->rendered->sensor() : nullptr;
}
const StageTimes& ClosedLoop2D::stage_times() const { return impl_->times; }

std::int64_t ClosedLoop2D::steps_total() const {
  return static_cast<std::int64_t>(std::llround(config_.duration_s * config_.rate_hz));
}

const control::CircleFlow& ClosedLoop2D::Impl::Feed(const control::CircleFlow& measured,
                                                    bool missing_flow) {
  std::copy(measured.flow_rad_per_s.begin(), measured.flow_rad_per_s.end(),
            fed.flow_rad_per_s.begin());
  std::copy(measured.valid.begin(), measured.valid.end(), fed.valid.begin());
  if (!missing_flow) {
    for (std::size_t i = 0; i < fed.size(); ++i) {
      if (!fed.valid[i]) {
        fed.valid[i] = 1;
        fed.flow_rad_per_s[i] = 0.0;
      }
    }
  }
  return fed;
}

double ClosedLoop2D::Bounce() {
  const double h = config_.height_m;
  const double yaw_before = state_.yaw_rad;
  // The gradient of the distance field points away from the nearest surface; central
  // differences at 1 mm resolve it far below the radius.
  constexpr double kH_m = 1e-3;
  for (int iter = 0; iter < 8; ++iter) {
    const double c = impl_->Clearance(state_.p_W, h);
    if (c >= config_.radius_m) break;
    const Eigen::Vector2d ex(kH_m, 0), ey(0, kH_m);
    Eigen::Vector2d grad((impl_->Clearance(state_.p_W + ex, h) -
                          impl_->Clearance(state_.p_W - ex, h)) / (2 * kH_m),
                         (impl_->Clearance(state_.p_W + ey, h) -
                          impl_->Clearance(state_.p_W - ey, h)) / (2 * kH_m));
    if (!(grad.norm() > 1e-6)) break;  // No horizontal direction out (e.g. a floor).
    const Eigen::Vector2d n = grad.normalized();
    Eigen::Vector2d dir(std::cos(state_.yaw_rad), std::sin(state_.yaw_rad));
    if (iter == 0 && dir.dot(n) < 0.0) {
      dir -= 2.0 * dir.dot(n) * n;
      state_.yaw_rad = std::atan2(dir.y(), dir.x());
    }
    state_.p_W += n * (config_.radius_m - c + 1e-6);
  }
  return WrapPi(state_.yaw_rad - yaw_before);
}

StepRecord ClosedLoop2D::Step() {
  const double h = config_.height_m;
  const Eigen::Vector3d p_WB(state_.p_W.x(), state_.p_W.y(), h);
  const Eigen::Vector3d v_WB_B(config_.speed_m_per_s, 0.0, 0.0);
  const Eigen::Vector3d w_WB_B(0.0, 0.0, impl_->yaw_rate_rad_per_s);
  const control::CircleFlow& measured =
      impl_->sensor->Measure(YawRotation(state_.yaw_rad), p_WB, v_WB_B, w_WB_B, dt_s_);
  StepRecord rec;
  rec.valid_fraction = measured.valid_fraction();
  const auto t_control = std::chrono::steady_clock::now();
  // What the gyro reported for the interval just flown: the rendered sensor's reading
  // (the one its derotation used, noise and bias included), else the true mean rate.
  const RenderedMeasurement* frame_pair = last_rendered();
  const double gyro_rad_per_s =
      frame_pair ? frame_pair->gyro_w_WB_B.z() : impl_->yaw_rate_rad_per_s;
  const control::ControlStep2D control = impl_->controller.Step(
      impl_->Feed(measured, config_.missing_flow), gyro_rad_per_s, config_.speed_m_per_s, dt_s_);
  rec.command = control.command;
  rec.belief = control.belief;
  state_ = impl_->unicycle.Step(state_, rec.command.yaw_rate_rad_per_s, dt_s_);
  impl_->yaw_rate_rad_per_s = rec.command.yaw_rate_rad_per_s;
  impl_->times.control_ms += MsSince(t_control);
  ++step_;

  // The nearest surface point seen is within nearest_seen of the old position,
  // so within nearest_seen + v dt of the new one: an exact bound for the point
  // query that keeps its search small (the result is the same distance).
  const double bound_m = impl_->sensor->nearest_seen_m() * (1.0 + 1e-5) +
                         config_.speed_m_per_s * dt_s_ + 1e-3;
  rec.clearance_m = impl_->Clearance(state_.p_W, h, bound_m);
  rec.collision = !(rec.clearance_m >= config_.radius_m);
  if (rec.collision) {
    ++contact_steps_;
    if (!in_contact_) ++collisions_;
    // The bounce turns the vehicle within the step: a gyro reports it in the mean.
    impl_->yaw_rate_rad_per_s += Bounce() / dt_s_;
  }
  in_contact_ = rec.collision;

  state_.yaw_rad = WrapPi(state_.yaw_rad);
  rec.step = step_;
  rec.t_s = static_cast<double>(step_) * dt_s_;
  rec.p_WB = Eigen::Vector3d(state_.p_W.x(), state_.p_W.y(), h);
  rec.yaw_rad = state_.yaw_rad;
  return rec;
}

}  // namespace wallflow::loop
