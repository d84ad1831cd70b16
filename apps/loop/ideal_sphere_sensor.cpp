#include "apps/loop/ideal_sphere_sensor.h"

#include "apps/loop/ideal_sensor.h"

#include <Eigen/LU>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <stdexcept>

#include "vision/motion_field.h"

namespace wallflow::loop {
namespace {

// R_BS must be a rotation to rounding of a hand-written or composed matrix.
constexpr double kRotationTolerance = 1e-9;

}  // namespace

IdealSphereSensor::IdealSphereSensor(const render::Scene& scene,
                                     const IdealSphereSensorParams& params)
    : scene_(&scene), params_(params), grid_(params.n_azimuth, params.n_elevation) {
  ValidateFlowNoise(params.noise_sigma_rad_per_s, params.noise_rel);
  const Eigen::Matrix3d& R = params.R_BS;
  if (!R.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > kRotationTolerance ||
      std::abs(R.determinant() - 1.0) > kRotationTolerance) {
    throw std::invalid_argument("ideal sphere sensor: R_BS is not a rotation");
  }
  rays_S_.reserve(grid_.size());
  for (std::size_t j = 0; j < grid_.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid_.n_azimuth(); ++i) rays_S_.push_back(grid_.ray_B(i, j));
  }
  const auto& meshes = scene.meshes();
  textureless_mesh_.resize(meshes.size(), 0);
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    textureless_mesh_[m] = scene.material_of(static_cast<unsigned>(m)).textureless ? 1 : 0;
    any_textureless_ = any_textureless_ || textureless_mesh_[m];
  }
}

IdealSphereMeasurement IdealSphereSensor::Measure(const Eigen::Matrix3d& R_WB,
                                                  const Eigen::Vector3d& p_WB,
                                                  const Eigen::Vector3d& v_WB_B,
                                                  std::mt19937_64& rng) const {
  const std::size_t n = grid_.size();
  IdealSphereMeasurement m{control::SphereFlow(grid_.n_azimuth(), grid_.n_elevation()),
                           std::vector<float>(n), 0.0};
  const Eigen::Matrix3d R_WS = R_WB * params_.R_BS;
  std::vector<Eigen::Vector3f> dirs_W(n);
  for (std::size_t k = 0; k < n; ++k) dirs_W[k] = (R_WS * rays_S_[k]).normalized().cast<float>();
  if (any_textureless_) {
    const std::vector<Eigen::Vector3f> origins_W(n, p_WB.cast<float>());
    std::vector<std::optional<render::Hit>> hits(n);
    scene_->IntersectMany(origins_W, dirs_W, hits);
    for (std::size_t k = 0; k < n; ++k) {
      if (!hits[k]) {
        m.ranges_m[k] = std::numeric_limits<float>::infinity();
        continue;
      }
      m.ranges_m[k] = hits[k]->range_m;
      if (hits[k]->mesh < textureless_mesh_.size() && textureless_mesh_[hits[k]->mesh]) {
        m.flow.valid[k] = 0;
      }
    }
  } else {
    scene_->Ranges(p_WB, dirs_W, m.ranges_m);
  }
  const Eigen::Vector3d v_S = params_.R_BS.transpose() * v_WB_B;
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!m.flow.valid[k]) continue;
    m.flow.flow_B[k] = vision::TranslationalFlow(rays_S_[k], m.ranges_m[k], v_S);
    const double mag = m.flow.flow_B[k].norm();
    if (mag > 0) sum += mag, ++count;
  }
  double sigma = params_.noise_sigma_rad_per_s;
  if (params_.noise_rel > 0.0 && count > 0) sigma = params_.noise_rel * sum / static_cast<double>(count);
  m.noise_sigma_rad_per_s = sigma;
  if (sigma > 0.0) {
    std::normal_distribution<double> noise(0.0, sigma);
    for (std::size_t k = 0; k < n; ++k) {
      if (!m.flow.valid[k]) continue;
      const Eigen::Vector3d& g = rays_S_[k];
      Eigen::Vector3d e(noise(rng), noise(rng), noise(rng));
      m.flow.flow_B[k] += e - e.dot(g) * g;
    }
  }
  return m;
}

}  // namespace wallflow::loop
