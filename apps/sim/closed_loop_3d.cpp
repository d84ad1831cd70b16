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

void ValidateOptions(const ClosedLoop3DOptions& o) {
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

ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& o,
                                   const ClosedLoop3DObserver& observer) {
  ValidateOptions(o);
  const auto sensor = MakeIdealSphereFlowSensor3D(scene, o);
  return RunClosedLoop3D(scene, *sensor, start, o, observer);
}

ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D& sensor,
                                   const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& o,
                                   const ClosedLoop3DObserver& observer) {
  ValidateOptions(o);
  const control::SphereGrid grid(o.n_azimuth, o.n_elevation);
  const control::Vehicle3D vehicle(o.speed_m_per_s);
  const control::WallFollower3D wall(grid, o.wall);
  const control::TerrainFollower terrain(grid, o.terrain);
  std::mt19937_64 rng(o.seed);
  const Eigen::Vector3d down_W(0, 0, -1);
  const StageTimes times_before = sensor.stage_times();
  double control_ms = 0.0;

  ClosedLoop3DResult r;
  control::Vehicle3DState s = start;
  Eigen::Matrix3d R_WB_prev = control::Vehicle3D::Orientation_WB(s);
  const auto steps = static_cast<long>(std::llround(o.duration_s / o.dt_s));
  if (o.record_samples) r.samples.reserve(static_cast<std::size_t>(steps) + 1);
  double sum = 0.0;
  std::size_t n_samples = 0;
  r.min_clearance_m = std::numeric_limits<double>::infinity();
  SphereSensorInput3D in;
  in.v_WB_B = Eigen::Vector3d(o.speed_m_per_s, 0, 0);
  in.dt_s = o.dt_s;
  in.want_B = o.steer_yaw;
  in.want_P = o.steer_pitch;
  for (long k = 0; k <= steps; ++k) {
    in.R_WB = control::Vehicle3D::Orientation_WB(s);
    in.p_WB = s.p_W;
    in.w_WB_B = k == 0 ? Eigen::Vector3d::Zero() : BodyRateBetween(R_WB_prev, in.R_WB, o.dt_s);
    R_WB_prev = in.R_WB;
    ClosedLoop3DSample f;
    f.t_s = static_cast<double>(k) * o.dt_s;
    f.state = s;
    f.clearance_m = scene.Clearance(s.p_W);
    const auto hit = scene.Intersect(s.p_W, down_W);
    f.altitude_m = hit ? hit->range_m : std::numeric_limits<double>::infinity();
    if (o.steer_yaw || o.steer_pitch) sensor.Measure(in, rng);
    const auto t_control = std::chrono::steady_clock::now();
    control::Vehicle3DInput u;
    if (o.steer_yaw) {
      f.wall = wall.Update(sensor.flow_B());
      f.valid_fraction_B = ValidFraction(sensor.flow_B());
      u.yaw_rate_rad_per_s = f.wall.rate_rad_per_s;
    }
    if (o.steer_pitch) {
      f.terrain = terrain.Update(sensor.flow_P()).plane;
      f.valid_fraction_P = ValidFraction(sensor.flow_P());
      const double m = o.max_abs_pitch_rad;
      u.pitch_rate_rad_per_s = std::clamp(-f.terrain.rate_rad_per_s, (-m - s.pitch_rad) / o.dt_s,
                                          (m - s.pitch_rad) / o.dt_s);
    }
    f.input = u;
    control_ms += MsSince(t_control);
    if (!o.record_samples) r.samples.clear();
    r.samples.push_back(f);
    sum += f.clearance_m;
    ++n_samples;
    r.min_clearance_m = std::min(r.min_clearance_m, f.clearance_m);
    if (f.clearance_m <= o.collision_radius_m) {
      ++r.collisions;
      if (o.stop_on_collision) break;
    }
    if (observer && !observer(r.samples.back(), k)) break;
    if (k < steps) s = vehicle.Step(s, u, o.dt_s);
  }
  r.mean_clearance_m = sum / static_cast<double>(n_samples);
  const StageTimes& t = sensor.stage_times();
  r.stage_times.render_ms = t.render_ms - times_before.render_ms;
  r.stage_times.flow_ms = t.flow_ms - times_before.flow_ms;
  r.stage_times.resample_ms = t.resample_ms - times_before.resample_ms;
  r.stage_times.ideal_ms = t.ideal_ms - times_before.ideal_ms;
  r.stage_times.control_ms = control_ms;
  return r;
}

}  // namespace wallflow::loop
