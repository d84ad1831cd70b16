#include "control/single_plane.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "control/wall_follower_3d.h"

namespace wallflow::control {
namespace {

// A normal this far from unit length is a caller's mistake, not rounding.
constexpr double kUnitTolerance = 1e-9;

SphereKappa KappaForSinglePlane(const SphereGrid& grid, double theta_rad, double psi_rad,
                                const std::vector<std::uint8_t>& flow_valid) {
  if (!(std::abs(psi_rad) < kPi / 2)) {
    throw std::invalid_argument("single plane: |psi| must be < pi/2, got " +
                                std::to_string(psi_rad));
  }
  if (!flow_valid.empty() && flow_valid.size() != grid.size()) {
    throw std::invalid_argument("single plane: flow mask of " + std::to_string(flow_valid.size()) +
                                " samples for a grid of " + std::to_string(grid.size()));
  }
  SphereFlow f =
      PlaneSphereFlow(grid, PlaneNormal_S(theta_rad, psi_rad), 1.0, Eigen::Vector3d::UnitX());
  if (!flow_valid.empty()) f.valid = flow_valid;
  return ComputeKappa(f, BandQuadratureWeights(grid));
}

}  // namespace

Eigen::Vector3d PlaneNormal_S(double theta_rad, double psi_rad) {
  const double cp = std::cos(psi_rad);
  return {cp * std::sin(theta_rad), cp * std::cos(theta_rad), std::sin(psi_rad)};
}

SphereFlow PlaneSphereFlow(const SphereGrid& grid, const Eigen::Vector3d& n_S, double distance_m,
                           const Eigen::Vector3d& v_S) {
  if (!(distance_m > 0) || !std::isfinite(distance_m)) {
    throw std::invalid_argument("plane distance must be > 0 m, got " + std::to_string(distance_m));
  }
  if (!(std::abs(n_S.norm() - 1.0) < kUnitTolerance)) {
    throw std::invalid_argument("plane normal must be unit, |n| = " + std::to_string(n_S.norm()));
  }
  SphereFlow f(grid.n_azimuth(), grid.n_elevation());
  for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
      const Eigen::Vector3d g = grid.ray_B(i, j);
      const double ng = n_S.dot(g);
      f.flow_B[grid.index(i, j)] =
          ng > 0 ? Eigen::Vector3d(-(v_S - v_S.dot(g) * g) * (ng / distance_m))
                 : Eigen::Vector3d::Zero();
    }
  }
  return f;
}

Eigen::Vector3d SinglePlaneKappa(double alpha_rad, double theta_rad, double psi_rad,
                                 double mu_per_s) {
  const double k = 2.0 * mu_per_s / 3.0;
  const double s = std::cos(psi_rad) * std::sin(alpha_rad + theta_rad);
  return {k * s * (std::cos(2 * alpha_rad) - 2.0), k * s * std::sin(2 * alpha_rad),
          k * std::sin(psi_rad) * std::cos(alpha_rad)};
}

Eigen::Vector2d SinglePlaneLambdaXY(double alpha_rad, double theta_rad, double psi_rad) {
  return ReferenceLambdaXY(alpha_rad, theta_rad, psi_rad);
}

double SinglePlaneQ(double theta, double psi, double theta_r, double psi_r) {
  const double c = std::cos(psi), cr = std::cos(psi_r);
  return 2 * kPi * c * c * std::sin(2 * theta) +
         kPi * c * cr * (5 * std::sin(theta_r - theta) - 2 * std::sin(theta + theta_r));
}

double SinglePlaneCost(double theta, double psi, double theta_r, double psi_r) {
  const double c = std::cos(psi), cr = std::cos(psi_r);
  return 0.5 * kPi *
         (c * c * (5 + 2 * std::cos(2 * theta)) -
          2 * c * cr * (5 * std::cos(theta - theta_r) + 2 * std::cos(theta + theta_r)) +
          cr * cr * (5 + 2 * std::cos(2 * theta_r)));
}

double SinglePlaneQSlope(double theta, double psi, double theta_r, double psi_r) {
  const double c = std::cos(psi), cr = std::cos(psi_r);
  return 4 * kPi * c * c * std::cos(2 * theta) -
         kPi * c * cr * (5 * std::cos(theta_r - theta) + 2 * std::cos(theta + theta_r));
}

double QForSinglePlane(const SphereGrid& grid, double theta_rad, double psi_rad,
                       double theta_ref_rad, double psi_ref_rad,
                       const std::vector<std::uint8_t>& flow_valid) {
  const SphereKappa k = KappaForSinglePlane(grid, theta_rad, psi_rad, flow_valid);
  if (!(k.mu3_per_s > 0)) return 0.0;
  return EvaluateReference3D(grid, k, theta_ref_rad, psi_ref_rad).q;
}

double CostForSinglePlane(const SphereGrid& grid, double theta_rad, double psi_rad,
                          double theta_ref_rad, double psi_ref_rad,
                          const std::vector<std::uint8_t>& flow_valid) {
  const SphereKappa k = KappaForSinglePlane(grid, theta_rad, psi_rad, flow_valid);
  if (!(k.mu3_per_s > 0)) return 0.0;
  return EvaluateReference3D(grid, k, theta_ref_rad, psi_ref_rad).cost;
}

double AnalyticScene3D::GroundHeight(double x_m) const {
  return sinusoid_z0_m + sinusoid_amplitude_m * std::sin(kTwoPi * x_m / sinusoid_wavelength_m);
}

double AnalyticScene3D::Range(const Eigen::Vector3d& p_W, const Eigen::Vector3d& ray_W,
                              double max_range_m) const {
  double best = std::numeric_limits<double>::infinity();
  for (const Plane& pl : planes) {
    const double ng = pl.normal_W.dot(ray_W);
    if (ng > 0) {
      const double t = (pl.offset_m - pl.normal_W.dot(p_W)) / ng;
      if (t >= 0 && t < best) best = t;
    }
  }
  if (sinusoid) {
    // f(t) = height of the ray point above the ground; |df/dt| <= |g_z| + slope |g_x|,
    // so stepping by f / that bound never passes the first root.
    const double slope = kTwoPi * std::abs(sinusoid_amplitude_m) / sinusoid_wavelength_m;
    const double lip = std::abs(ray_W.z()) + slope * std::abs(ray_W.x());
    const double limit = std::min(best, max_range_m);
    auto f = [&](double t) { return p_W.z() + t * ray_W.z() - GroundHeight(p_W.x() + t * ray_W.x()); };
    // A ray that climbs faster than any slope and starts above the crests never hits.
    const bool escapes = ray_W.z() >= slope * std::abs(ray_W.x()) && f(0) > 0;
    if (!escapes && lip > 0) {
      double t = 0.0, ft = f(0.0);
      for (int it = 0; it < 100000 && t < limit; ++it) {
        if (ft <= 1e-9) {
          best = std::min(best, t);
          break;
        }
        t += ft / lip;
        ft = f(t);
      }
    }
  }
  return best <= max_range_m ? best : std::numeric_limits<double>::infinity();
}

double AnalyticScene3D::Clearance(const Eigen::Vector3d& p_W) const {
  double c = std::numeric_limits<double>::infinity();
  for (const Plane& pl : planes) c = std::min(c, pl.offset_m - pl.normal_W.dot(p_W));
  if (sinusoid) c = std::min(c, p_W.z() - GroundHeight(p_W.x()));
  return c;
}

SphereFlow SampleSphereFlow(const SphereGrid& grid, const Eigen::Matrix3d& R_WS,
                            const Eigen::Vector3d& p_W, const Eigen::Vector3d& v_S,
                            const AnalyticScene3D& scene) {
  SphereFlow f(grid.n_azimuth(), grid.n_elevation());
  for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
      const Eigen::Vector3d g = grid.ray_B(i, j);
      const double r = scene.Range(p_W, R_WS * g);
      f.flow_B[grid.index(i, j)] = std::isfinite(r) && r > 0
                                       ? Eigen::Vector3d(-(v_S - v_S.dot(g) * g) / r)
                                       : Eigen::Vector3d::Zero();
    }
  }
  return f;
}

}  // namespace wallflow::control
