#include "apps/loop/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <fmt/format.h>
#include <stdexcept>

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

}  // namespace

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

void ValidateSimConfig(const SimConfig& c) {
  if (c.sensor != "ideal") {
    if (c.sensor == "rendered") {
      throw std::invalid_argument(
          "--sensor rendered: the rendered sensor is not available yet; use --sensor ideal");
    }
    throw std::invalid_argument(fmt::format("--sensor: expected ideal, got '{}'", c.sensor));
  }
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
        sensor(scene, IdealSensorParams{c.bearings, c.flow_noise_rad_per_s, c.flow_noise_rel}),
        follower(MakeParams(c)),
        unicycle(c.speed_m_per_s),
        rng(c.seed) {}

  static control::WallFollower2DParams MakeParams(const SimConfig& c) {
    control::WallFollower2DParams p;
    p.side = c.side;
    p.distance_control = c.distance_control;
    p.mu_ref_per_s = c.speed_m_per_s / c.distance_m;
    p.gain_k_s = c.gain_k_s;
    p.steering_gain = c.steering_gain;
    if (c.max_yaw_rate_rad_per_s > 0.0) p.max_yaw_rate_rad_per_s = c.max_yaw_rate_rad_per_s;
    return p;
  }

  /// Distance from the vehicle's centre to the nearest surface (m); +inf if
  /// nothing lies within max_radius_m (a bound that only speeds up the query).
  double Clearance(const Eigen::Vector2d& p_W, double height_m,
                   double max_radius_m = std::numeric_limits<double>::infinity()) const {
    return scene.Clearance(Eigen::Vector3d(p_W.x(), p_W.y(), height_m), max_radius_m);
  }

  render::Scene scene;
  IdealSensor2D sensor;
  control::WallFollower2D follower;
  control::Unicycle unicycle;
  std::mt19937_64 rng;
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
}

ClosedLoop2D::ClosedLoop2D(ClosedLoop2D&&) noexcept = default;
ClosedLoop2D::~ClosedLoop2D() = default;

const render::Scene& ClosedLoop2D::scene() const { return impl_->scene; }

std::int64_t ClosedLoop2D::steps_total() const {
  return static_cast<std::int64_t>(std::llround(config_.duration_s * config_.rate_hz));
}

StepRecord ClosedLoop2D::Step() {
  const double h = config_.height_m;
  const Eigen::Vector3d p_WB(state_.p_W.x(), state_.p_W.y(), h);
  const Eigen::Vector3d v_WB_B(config_.speed_m_per_s, 0.0, 0.0);
  const IdealMeasurement m = impl_->sensor.Measure(YawRotation(state_.yaw_rad), p_WB, v_WB_B,
                                                   impl_->rng);
  StepRecord rec;
  rec.command = impl_->follower.Update(m.flow);
  rec.valid_fraction = m.flow.valid_fraction();
  state_ = impl_->unicycle.Step(state_, rec.command.yaw_rate_rad_per_s, dt_s_);
  ++step_;

  // The nearest ray hit is a surface point within min_range of the old position,
  // so within min_range + v dt of the new one: an exact bound for the point
  // query that keeps its search small (the result is the same distance).
  float min_range_m = std::numeric_limits<float>::infinity();
  for (float r : m.ranges_m) min_range_m = std::min(min_range_m, r);
  const double bound_m = static_cast<double>(min_range_m) * (1.0 + 1e-5) +
                         config_.speed_m_per_s * dt_s_ + 1e-3;
  rec.clearance_m = impl_->Clearance(state_.p_W, h, bound_m);
  rec.collision = !(rec.clearance_m >= config_.radius_m);
  if (rec.collision) {
    ++contact_steps_;
    if (!in_contact_) ++collisions_;
    // Bounce: the gradient of the distance field points away from the nearest
    // surface; central differences at 1 mm resolve it far below the radius.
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
