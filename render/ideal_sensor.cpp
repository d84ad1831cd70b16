#include "render/ideal_sensor.h"

#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <stdexcept>

#include "control/frames.h"
#include "vision/motion_field.h"

namespace wallflow::render {

void ValidateFlowNoise(double sigma_rad_per_s, double rel) {
  if (!(sigma_rad_per_s >= 0.0) || !std::isfinite(sigma_rad_per_s)) {
    throw std::invalid_argument(
        fmt::format("--flow-noise must be finite and >= 0, got {}", sigma_rad_per_s));
  }
  if (!(rel >= 0.0) || !std::isfinite(rel)) {
    throw std::invalid_argument(fmt::format("--flow-noise-rel must be finite and >= 0, got {}", rel));
  }
  if (sigma_rad_per_s > 0.0 && rel > 0.0) {
    throw std::invalid_argument("--flow-noise and --flow-noise-rel exclude each other");
  }
}

IdealSensor2D::IdealSensor2D(const render::Scene& scene, const IdealSensorParams& params)
    : scene_(&scene), params_(params), grid_(params.bearings) {
  ValidateFlowNoise(params.noise_sigma_rad_per_s, params.noise_rel);
  rays_B_.reserve(grid_.size());
  for (std::size_t i = 0; i < grid_.size(); ++i) {
    rays_B_.push_back(RayFromAzimuthElevation(grid_.alpha_rad(i), 0.0));
  }
  const auto& meshes = scene.meshes();
  textureless_mesh_.resize(meshes.size(), 0);
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    textureless_mesh_[m] = scene.material_of(static_cast<unsigned>(m)).textureless ? 1 : 0;
    any_textureless_ = any_textureless_ || textureless_mesh_[m];
  }
}

IdealMeasurement IdealSensor2D::Measure(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                                        const Eigen::Vector3d& v_WB_B,
                                        std::mt19937_64& rng) const {
  const std::size_t n = grid_.size();
  IdealMeasurement m{control::CircleFlow(n), std::vector<float>(n), 0.0};
  std::vector<Eigen::Vector3f> dirs_W(n);
  for (std::size_t i = 0; i < n; ++i) dirs_W[i] = (R_WB * rays_B_[i]).cast<float>();

  if (any_textureless_) {
    const std::vector<Eigen::Vector3f> origins_W(n, p_WB.cast<float>());
    std::vector<std::optional<render::Hit>> hits(n);
    scene_->IntersectMany(origins_W, dirs_W, hits);
    for (std::size_t i = 0; i < n; ++i) {
      if (!hits[i]) {
        m.ranges_m[i] = std::numeric_limits<float>::infinity();
      } else {
        m.ranges_m[i] = hits[i]->range_m;
        if (hits[i]->mesh < textureless_mesh_.size() && textureless_mesh_[hits[i]->mesh]) {
          m.flow.valid[i] = 0;
        }
      }
    }
  } else {
    scene_->Ranges(p_WB, dirs_W, m.ranges_m);
  }

  double sum_abs = 0.0;
  std::size_t n_valid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.flow.valid[i]) continue;
    const double r = m.ranges_m[i];  // +inf -> zero flow (motion_field.h).
    const Eigen::Vector3d dg_dt = vision::TranslationalFlow(rays_B_[i], r, v_WB_B);
    m.flow.flow_rad_per_s[i] = vision::AzimuthalRate(dg_dt, grid_.alpha_rad(i));
    sum_abs += std::abs(m.flow.flow_rad_per_s[i]);
    ++n_valid;
  }

  double sigma = params_.noise_sigma_rad_per_s;
  if (params_.noise_rel > 0.0 && n_valid > 0) {
    sigma = params_.noise_rel * sum_abs / static_cast<double>(n_valid);
  }
  m.noise_sigma_rad_per_s = sigma;
  if (sigma > 0.0) {
    // std::normal_distribution's output is implementation
    // defined but fixed for one standard library, which is what determinism needs.
    std::normal_distribution<double> noise(0.0, sigma);
    for (std::size_t i = 0; i < n; ++i) {
      if (m.flow.valid[i]) m.flow.flow_rad_per_s[i] += noise(rng);
    }
  }
  return m;
}

}  // namespace wallflow::render
