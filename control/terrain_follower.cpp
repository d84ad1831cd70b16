#include "control/terrain_follower.h"

#include <algorithm>
#include <array>
#include <random>
#include <cmath>
#include <stdexcept>
#include <string>

#include "control/single_plane.h"

namespace wallflow::control {
namespace {

WallFollower3DParams GroundBelow(WallFollower3DParams p) {
  p.side = PlaneSide::kLeft;
  return p;
}

}  // namespace

Eigen::Matrix3d PitchFrame_R_BP() {
  Eigen::Matrix3d R_BP;
  R_BP.col(0) = Eigen::Vector3d::UnitX();
  R_BP.col(1) = -Eigen::Vector3d::UnitZ();
  R_BP.col(2) = Eigen::Vector3d::UnitY();
  return R_BP;
}

SphereResampler::SphereResampler(const SphereGrid& grid_A, const Eigen::Matrix3d& R_AS,
                                 const SphereGrid& grid_S)
    : grid_A_(grid_A), grid_S_(grid_S), R_AS_(R_AS), index_(4 * grid_S.size()),
      weight_(4 * grid_S.size()) {
  const auto na = static_cast<long>(grid_A.n_azimuth()), ne = static_cast<long>(grid_A.n_elevation());
  for (std::size_t j = 0; j < grid_S.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid_S.n_azimuth(); ++i) {
      const Eigen::Vector3d g_A = R_AS * grid_S.ray_B(i, j);
      const double alpha = WrapTwoPi(std::atan2(g_A.y(), g_A.x()));
      const double beta = std::asin(std::clamp(g_A.z(), -1.0, 1.0));
      const double u = alpha / grid_A.azimuth_step_rad() - 0.5;
      const double v = (beta + kPi / 2) / grid_A.elevation_step_rad() - 0.5;
      const double uf = std::floor(u), vf = std::floor(v);
      const double fu = u - uf;
      double fv = v - vf;
      const long i0 = ((static_cast<long>(uf) % na) + na) % na, i1 = (i0 + 1) % na;
      long j0 = static_cast<long>(vf), j1 = j0 + 1;
      // Beyond the first and last rings the field is held constant (clamped).
      if (j0 < 0) { j0 = j1 = 0; fv = 0; }
      if (j1 > ne - 1) { j0 = j1 = ne - 1; fv = 0; }
      const std::size_t s = 4 * grid_S.index(i, j);
      const auto I = [&](long a, long b) {
        return grid_A.index(static_cast<std::size_t>(a), static_cast<std::size_t>(b));
      };
      index_[s] = I(i0, j0), index_[s + 1] = I(i1, j0), index_[s + 2] = I(i0, j1), index_[s + 3] = I(i1, j1);
      weight_[s] = (1 - fu) * (1 - fv), weight_[s + 1] = fu * (1 - fv);
      weight_[s + 2] = (1 - fu) * fv, weight_[s + 3] = fu * fv;
    }
  }
}

SphereFlow SphereResampler::Resample(const SphereFlow& flow_A) const {
  const SphereGrid& ga = flow_A.grid;
  if (ga.n_azimuth() != grid_A_.n_azimuth() || ga.n_elevation() != grid_A_.n_elevation() ||
      flow_A.flow_B.size() != ga.size() || flow_A.valid.size() != ga.size()) {
    throw std::invalid_argument("SphereResampler: flow of " + std::to_string(flow_A.flow_B.size()) +
                                " samples on a " + std::to_string(ga.n_azimuth()) + "x" +
                                std::to_string(ga.n_elevation()) + " grid, expected " +
                                std::to_string(grid_A_.n_azimuth()) + "x" +
                                std::to_string(grid_A_.n_elevation()));
  }
  SphereFlow out(grid_S_.n_azimuth(), grid_S_.n_elevation());
  const Eigen::Matrix3d R_SA = R_AS_.transpose();
  for (std::size_t j = 0; j < grid_S_.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid_S_.n_azimuth(); ++i) {
      const std::size_t t = grid_S_.index(i, j), s = 4 * t;
      bool ok = true;
      Eigen::Vector3d f = Eigen::Vector3d::Zero();
      for (std::size_t k = s; k < s + 4; ++k) {
        if (weight_[k] == 0.0) continue;
        if (!flow_A.valid[index_[k]]) {
          ok = false;
          break;
        }
        f += weight_[k] * flow_A.flow_B[index_[k]];
      }
      if (!ok) {
        out.valid[t] = 0;
        out.flow_B[t] = Eigen::Vector3d::Zero();
        continue;
      }
      // Interpolated tangent vectors leave the tangent plane slightly: project back.
      const Eigen::Vector3d g_A = R_AS_ * grid_S_.ray_B(i, j);
      out.flow_B[t] = R_SA * (f - f.dot(g_A) * g_A);
    }
  }
  return out;
}

SphereFlow ResampleSphereFlow(const SphereFlow& flow_A, const Eigen::Matrix3d& R_AS,
                              const SphereGrid& grid_S) {
  if (flow_A.flow_B.size() != flow_A.grid.size() || flow_A.valid.size() != flow_A.grid.size()) {
    throw std::invalid_argument("ResampleSphereFlow: " + std::to_string(flow_A.flow_B.size()) +
                                " vectors for a grid of " + std::to_string(flow_A.grid.size()));
  }
  return SphereResampler(flow_A.grid, R_AS, grid_S).Resample(flow_A);
}

TerrainFollower::TerrainFollower(const SphereGrid& grid_P, const TerrainFollowerParams& params)
    : follower_(grid_P, GroundBelow(params.plane)) {}

TerrainCommand TerrainFollower::Update(const SphereFlow& flow_P) const {
  TerrainCommand c;
  c.plane = follower_.Update(flow_P);
  c.pitch_rate_rad_per_s = -c.plane.rate_rad_per_s;
  return c;
}

WallTerrainFollower::WallTerrainFollower(const SphereGrid& grid_B, const WallFollower3DParams& wall,
                                         const SphereGrid& grid_P,
                                         const TerrainFollowerParams& terrain)
    : wall_(grid_B, wall), terrain_(grid_P, terrain) {}

WallTerrainCommand WallTerrainFollower::Update(const SphereFlow& flow_B,
                                               const SphereFlow& flow_P) const {
  WallTerrainCommand c;
  c.wall = wall_.Update(flow_B);
  c.terrain = terrain_.Update(flow_P);
  c.yaw_rate_rad_per_s = c.wall.rate_rad_per_s;
  c.pitch_rate_rad_per_s = c.terrain.pitch_rate_rad_per_s;
  return c;
}

FlightLog3D FlyAnalytic(const AnalyticScene3D& scene, const Vehicle3DState& start,
                        const FlightOptions3D& options) {
  if (!(options.dt_s > 0) || !(options.duration_s >= 0) || !(options.speed_m_per_s > 0)) {
    throw std::invalid_argument("FlyAnalytic: dt, duration and speed must be positive, got dt=" +
                                std::to_string(options.dt_s) + " duration=" +
                                std::to_string(options.duration_s));
  }
  const SphereGrid grid(options.n_azimuth, options.n_elevation);
  const Vehicle3D vehicle(options.speed_m_per_s);
  const WallFollower3D wall(grid, options.wall);
  const TerrainFollower terrain(grid, options.terrain);
  const Eigen::Matrix3d R_BP = PitchFrame_R_BP();
  const Eigen::Vector3d v_B(options.speed_m_per_s, 0, 0);
  if (!(options.max_abs_pitch_rad > 0 && options.max_abs_pitch_rad <= kPi / 2)) {
    throw std::invalid_argument("FlyAnalytic: max_abs_pitch_rad must be in (0, pi/2], got " +
                                std::to_string(options.max_abs_pitch_rad));
  }
  if (!(options.flow_noise_rad_per_s >= 0) || !std::isfinite(options.flow_noise_rad_per_s)) {
    throw std::invalid_argument("FlyAnalytic: flow noise must be >= 0 rad/s, got " +
                                std::to_string(options.flow_noise_rad_per_s));
  }
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto add_noise = [&](SphereFlow& f) {
    if (options.flow_noise_rad_per_s == 0.0) return;
    for (std::size_t k = 0; k < f.flow_B.size(); ++k) {
      const Eigen::Vector3d g = grid.ray_B(k % grid.n_azimuth(), k / grid.n_azimuth());
      Eigen::Vector3d n(noise(rng), noise(rng), noise(rng));
      n -= n.dot(g) * g;
      f.flow_B[k] += options.flow_noise_rad_per_s * n;
    }
  };
  FlightLog3D log;
  Vehicle3DState s = start;
  const auto steps = static_cast<long>(std::llround(options.duration_s / options.dt_s));
  for (long k = 0; k <= steps; ++k) {
    const Eigen::Matrix3d R_WB = Vehicle3D::Orientation_WB(s);
    FlightSample3D f;
    f.t_s = static_cast<double>(k) * options.dt_s;
    f.state = s;
    f.clearance_m = scene.Clearance(s.p_W);
    Vehicle3DInput u;
    if (options.steer_yaw) {
      SphereFlow flow_B = SampleSphereFlow(grid, R_WB, s.p_W, v_B, scene);
      add_noise(flow_B);
      f.wall = wall.Update(flow_B);
      u.yaw_rate_rad_per_s = f.wall.rate_rad_per_s;
    }
    if (options.steer_pitch) {
      // x_P = x_B, so the velocity in P is also (v, 0, 0).
      SphereFlow flow_P = SampleSphereFlow(grid, R_WB * R_BP, s.p_W, v_B, scene);
      add_noise(flow_P);
      f.terrain = terrain.Update(flow_P).plane;
      // Saturate so that the exact step ends inside the pitch envelope.
      const double m = options.max_abs_pitch_rad;
      u.pitch_rate_rad_per_s = std::clamp(-f.terrain.rate_rad_per_s, (-m - s.pitch_rad) / options.dt_s,
                                          (m - s.pitch_rad) / options.dt_s);
    }
    f.input = u;
    log.samples.push_back(f);
    if (f.clearance_m <= 0) {
      log.collided = true;
      break;
    }
    if (k < steps) s = vehicle.Step(s, u, options.dt_s);
  }
  return log;
}

}  // namespace wallflow::control
