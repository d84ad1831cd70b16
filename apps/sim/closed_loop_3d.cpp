#include "apps/sim/closed_loop_3d.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <random>
#include <stdexcept>

#include "render/ideal_sphere_sensor.h"

namespace wallflow::loop {

namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

double ValidFraction(const control::SphereFlow& f) {
  std::size_t n = 0;
  for (std::uint8_t v : f.valid) n += v ? 1 : 0;
  return f.valid.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(f.valid.size());
}

/// The ideal sphere sensor in B and in P: exact flow at the current pose.
class IdealSphereFlowSensor3D final : public SphereFlowSensor3D {
 public:
  IdealSphereFlowSensor3D(const render::Scene& scene, const ClosedLoop3DOptions& o)
      : sensor_B_(scene, Params(o, Eigen::Matrix3d::Identity())),
        sensor_P_(scene, Params(o, control::PitchFrame_R_BP())) {
    m_B_.flow = control::SphereFlow(o.n_azimuth, o.n_elevation);
    m_P_.flow = control::SphereFlow(o.n_azimuth, o.n_elevation);
  }
  void Measure(const SphereSensorInput3D& in, std::mt19937_64& rng) override {
    const auto t0 = std::chrono::steady_clock::now();
    if (in.want_B && in.want_P) {
      render::IdealSphereSensor::MeasureBoth(sensor_B_, sensor_P_, in.R_WB, in.p_WB, in.v_WB_B, rng, &m_B_,
                                     &m_P_);
    } else if (in.want_B) {
      sensor_B_.MeasureInto(in.R_WB, in.p_WB, in.v_WB_B, rng, &m_B_);
    } else if (in.want_P) {
      sensor_P_.MeasureInto(in.R_WB, in.p_WB, in.v_WB_B, rng, &m_P_);
    }
    times_.ideal_ms += MsSince(t0);
  }
  const control::SphereFlow& flow_B() const override { return m_B_.flow; }
  const control::SphereFlow& flow_P() const override { return m_P_.flow; }

 private:
  static render::IdealSphereSensorParams Params(const ClosedLoop3DOptions& o, const Eigen::Matrix3d& R_BS) {
    render::IdealSphereSensorParams sp;
    sp.n_azimuth = o.n_azimuth;
    sp.n_elevation = o.n_elevation;
    sp.noise_sigma_rad_per_s = o.noise_sigma_rad_per_s;
    sp.noise_rel = o.noise_rel;
    sp.R_BS = R_BS;
    return sp;
  }
  render::IdealSphereSensor sensor_B_, sensor_P_;
  render::IdealSphereMeasurement m_B_, m_P_;
};

const ClosedLoop3DOptions& Validated(const ClosedLoop3DOptions& o) {
  if (!(o.dt_s > 0) || !std::isfinite(o.dt_s)) {
    throw std::invalid_argument(fmt::format("3D loop: dt must be > 0 s, got {}", o.dt_s));
  }
  if (!(o.duration_s >= 0) || !std::isfinite(o.duration_s)) {
    throw std::invalid_argument(fmt::format("3D loop: --duration must be >= 0 s, got {}", o.duration_s));
  }
  if (!(o.max_abs_pitch_rad > 0 && o.max_abs_pitch_rad <= kPi / 2)) {
    throw std::invalid_argument(
        fmt::format("3D loop: max |pitch| must be in (0, pi/2], got {}", o.max_abs_pitch_rad));
  }
  if (!(o.collision_radius_m > 0) || !std::isfinite(o.collision_radius_m)) {
    throw std::invalid_argument(
        fmt::format("3D loop: collision radius must be > 0 m, got {}", o.collision_radius_m));
  }
  return o;
}

}  // namespace

Eigen::Vector3d BodyRateBetween(const Eigen::Matrix3d& R_WB0, const Eigen::Matrix3d& R_WB1,
                                double dt_s) {
  const Eigen::AngleAxisd aa(R_WB0.transpose() * R_WB1);
  return aa.axis() * (aa.angle() / dt_s);
}

std::unique_ptr<SphereFlowSensor3D> MakeIdealSphereFlowSensor3D(const render::Scene& scene,
                                                                const ClosedLoop3DOptions& options) {
  return std::make_unique<IdealSphereFlowSensor3D>(scene, options);
}

ClosedLoop3D::ClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
                           const ClosedLoop3DOptions& options)
    : ClosedLoop3D(scene, nullptr, start, options) {}

ClosedLoop3D::ClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D& sensor,
                           const control::Vehicle3DState& start, const ClosedLoop3DOptions& options)
    : ClosedLoop3D(scene, &sensor, start, options) {}

ClosedLoop3D::ClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D* sensor,
                           const control::Vehicle3DState& start, const ClosedLoop3DOptions& options)
    : scene_(&scene),
      options_(Validated(options)),
      owned_sensor_(sensor ? nullptr : MakeIdealSphereFlowSensor3D(scene, options_)),
      sensor_(sensor ? sensor : owned_sensor_.get()),
      grid_(options_.n_azimuth, options_.n_elevation),
      vehicle_(options_.speed_m_per_s),
      wall_(grid_, options_.wall),
      terrain_(grid_, options_.terrain),
      rng_(options_.seed),
      times_before_(sensor_->stage_times()),
      state_(start),
      R_WB_prev_(control::Vehicle3D::Orientation_WB(start)),
      steps_(static_cast<long>(std::llround(options_.duration_s / options_.dt_s))),
      min_clearance_m_(std::numeric_limits<double>::infinity()) {}

ClosedLoop3D::ClosedLoop3D(ClosedLoop3D&&) noexcept = default;
ClosedLoop3D::~ClosedLoop3D() = default;

ClosedLoop3DSample ClosedLoop3D::Step() {
  const ClosedLoop3DOptions& o = options_;
  const long k = k_++;
  SphereSensorInput3D in;
  in.v_WB_B = Eigen::Vector3d(o.speed_m_per_s, 0, 0);
  in.dt_s = o.dt_s;
  in.want_B = o.steer_yaw;
  in.want_P = o.steer_pitch;
  in.R_WB = control::Vehicle3D::Orientation_WB(state_);
  in.p_WB = state_.p_W;
  in.w_WB_B = k == 0 ? Eigen::Vector3d::Zero() : BodyRateBetween(R_WB_prev_, in.R_WB, o.dt_s);
  R_WB_prev_ = in.R_WB;
  ClosedLoop3DSample f;
  f.t_s = static_cast<double>(k) * o.dt_s;
  f.state = state_;
  f.clearance_m = scene_->Clearance(state_.p_W);
  const auto hit = scene_->Intersect(state_.p_W, Eigen::Vector3d(0, 0, -1));
  f.altitude_m = hit ? hit->range_m : std::numeric_limits<double>::infinity();
  if (o.steer_yaw || o.steer_pitch) sensor_->Measure(in, rng_);
  const auto t_control = std::chrono::steady_clock::now();
  control::Vehicle3DInput u;
  if (o.steer_yaw) {
    f.wall = wall_.Update(sensor_->flow_B());
    f.valid_fraction_B = ValidFraction(sensor_->flow_B());
    u.yaw_rate_rad_per_s = f.wall.rate_rad_per_s;
  }
  if (o.steer_pitch) {
    f.terrain = terrain_.Update(sensor_->flow_P()).plane;
    f.valid_fraction_P = ValidFraction(sensor_->flow_P());
    const double m = o.max_abs_pitch_rad;
    u.pitch_rate_rad_per_s = std::clamp(-f.terrain.rate_rad_per_s, (-m - state_.pitch_rad) / o.dt_s,
                                        (m - state_.pitch_rad) / o.dt_s);
  }
  f.input = u;
  control_ms_ += MsSince(t_control);
  sum_clearance_m_ += f.clearance_m;
  min_clearance_m_ = std::min(min_clearance_m_, f.clearance_m);
  if (f.clearance_m <= o.collision_radius_m) {
    ++collisions_;
    if (o.stop_on_collision) done_ = true;
  }
  if (k == steps_) done_ = true;
  if (!done_) state_ = vehicle_.Step(state_, u, o.dt_s);
  return f;
}

double ClosedLoop3D::mean_clearance_m() const {
  return sum_clearance_m_ / static_cast<double>(k_);
}

StageTimes ClosedLoop3D::stage_times() const {
  const StageTimes& t = sensor_->stage_times();
  StageTimes d;
  d.render_ms = t.render_ms - times_before_.render_ms;
  d.flow_ms = t.flow_ms - times_before_.flow_ms;
  d.resample_ms = t.resample_ms - times_before_.resample_ms;
  d.ideal_ms = t.ideal_ms - times_before_.ideal_ms;
  d.control_ms = control_ms_;
  return d;
}

namespace {

ClosedLoop3DResult RunToEnd(ClosedLoop3D& loop) {
  ClosedLoop3DResult r;
  r.samples.reserve(static_cast<std::size_t>(loop.steps_total()) + 1);
  while (!loop.done()) r.samples.push_back(loop.Step());
  r.collisions = loop.collisions();
  r.min_clearance_m = loop.min_clearance_m();
  r.mean_clearance_m = loop.mean_clearance_m();
  r.stage_times = loop.stage_times();
  return r;
}

}  // namespace

ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& options) {
  ClosedLoop3D loop(scene, start, options);
  return RunToEnd(loop);
}

ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D& sensor,
                                   const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& options) {
  ClosedLoop3D loop(scene, sensor, start, options);
  return RunToEnd(loop);
}

}  // namespace wallflow::loop
