#include "apps/loop/closed_loop_3d.h"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <random>
#include <stdexcept>

#include "apps/loop/ideal_sphere_sensor.h"

namespace wallflow::loop {

ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& o,
                                   const ClosedLoop3DObserver& observer) {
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
  IdealSphereSensorParams sp;
  sp.n_azimuth = o.n_azimuth;
  sp.n_elevation = o.n_elevation;
  sp.noise_sigma_rad_per_s = o.noise_sigma_rad_per_s;
  sp.noise_rel = o.noise_rel;
  const IdealSphereSensor sensor_B(scene, sp);
  sp.R_BS = control::PitchFrame_R_BP();
  const IdealSphereSensor sensor_P(scene, sp);
  const control::Vehicle3D vehicle(o.speed_m_per_s);
  const control::WallFollower3D wall(sensor_B.grid(), o.wall);
  const control::TerrainFollower terrain(sensor_P.grid(), o.terrain);
  std::mt19937_64 rng(o.seed);
  const Eigen::Vector3d v_B(o.speed_m_per_s, 0, 0);
  const Eigen::Vector3d down_W(0, 0, -1);

  ClosedLoop3DResult r;
  control::Vehicle3DState s = start;
  const auto steps = static_cast<long>(std::llround(o.duration_s / o.dt_s));
  if (o.record_samples) r.samples.reserve(static_cast<std::size_t>(steps) + 1);
  double sum = 0.0;
  std::size_t n_samples = 0;
  r.min_clearance_m = std::numeric_limits<double>::infinity();
  for (long k = 0; k <= steps; ++k) {
    const Eigen::Matrix3d R_WB = control::Vehicle3D::Orientation_WB(s);
    ClosedLoop3DSample f;
    f.t_s = static_cast<double>(k) * o.dt_s;
    f.state = s;
    f.clearance_m = scene.Clearance(s.p_W);
    const auto hit = scene.Intersect(s.p_W, down_W);
    f.altitude_m = hit ? hit->range_m : std::numeric_limits<double>::infinity();
    control::Vehicle3DInput u;
    if (o.steer_yaw) {
      f.wall = wall.Update(sensor_B.Measure(R_WB, s.p_W, v_B, rng).flow);
      u.yaw_rate_rad_per_s = f.wall.rate_rad_per_s;
    }
    if (o.steer_pitch) {
      f.terrain = terrain.Update(sensor_P.Measure(R_WB, s.p_W, v_B, rng).flow).plane;
      const double m = o.max_abs_pitch_rad;
      u.pitch_rate_rad_per_s = std::clamp(-f.terrain.rate_rad_per_s, (-m - s.pitch_rad) / o.dt_s,
                                          (m - s.pitch_rad) / o.dt_s);
    }
    f.input = u;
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
  return r;
}

}  // namespace wallflow::loop
