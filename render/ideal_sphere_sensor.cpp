#include "render/ideal_sphere_sensor.h"

#include "render/ideal_sensor.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <stdexcept>

#include "vision/motion_field.h"

namespace wallflow::render {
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

double AddSphereFlowNoise(control::SphereFlow& flow, double sigma_rad_per_s, double rel,
                          std::mt19937_64& rng, std::span<const Eigen::Vector3d> rays) {
  const std::size_t n = flow.grid.size();
  double sigma = sigma_rad_per_s;
  if (rel > 0.0) {
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (!flow.valid[k]) continue;
      const double mag = flow.flow_B[k].norm();
      if (mag > 0) sum += mag, ++count;
    }
    sigma = count > 0 ? rel * sum / static_cast<double>(count) : sigma_rad_per_s;
  }
  if (sigma > 0.0) {
    std::normal_distribution<double> noise(0.0, sigma);
    const std::size_t na = flow.grid.n_azimuth();
    for (std::size_t k = 0; k < n; ++k) {
      if (!flow.valid[k]) continue;
      const Eigen::Vector3d g = rays.size() == n ? rays[k] : flow.grid.ray_B(k % na, k / na);
      Eigen::Vector3d e(noise(rng), noise(rng), noise(rng));
      flow.flow_B[k] += e - e.dot(g) * g;
    }
  }
  return sigma;
}

void IdealSphereSensor::Prepare(IdealSphereMeasurement* m) const {
  const std::size_t n = grid_.size();
  if (m->flow.grid.n_azimuth() != grid_.n_azimuth() || m->flow.grid.n_elevation() != grid_.n_elevation()) {
    m->flow = control::SphereFlow(grid_.n_azimuth(), grid_.n_elevation());
  }
  std::fill(m->flow.valid.begin(), m->flow.valid.end(), std::uint8_t{1});
  std::fill(m->flow.flow_B.begin(), m->flow.flow_B.end(), Eigen::Vector3d::Zero());
  m->ranges_m.resize(n);
}

void IdealSphereSensor::Directions_W(const Eigen::Matrix3d& R_WB, Eigen::Vector3f* dirs_W) const {
  const Eigen::Matrix3d R_WS = R_WB * params_.R_BS;
  for (std::size_t k = 0; k < rays_S_.size(); ++k) {
    dirs_W[k] = (R_WS * rays_S_[k]).normalized().cast<float>();
  }
}

void IdealSphereSensor::Cast(const Eigen::Vector3d& p_WB, std::span<const Eigen::Vector3f> dirs_W,
                             std::span<float> ranges_m, std::span<std::uint8_t> valid,
                             std::vector<std::optional<render::Hit>>* hits) const {
  const std::size_t n = dirs_W.size();
  if (!any_textureless_) {
    scene_->Ranges(p_WB, dirs_W, ranges_m);
    return;
  }
  // Textureless meshes: full hits, to know what each ray met.
  thread_local std::vector<Eigen::Vector3f> origins_W;
  origins_W.assign(n, p_WB.cast<float>());
  hits->resize(n);
  scene_->IntersectMany(origins_W, dirs_W, *hits);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& h = (*hits)[k];
    if (!h) {
      ranges_m[k] = std::numeric_limits<float>::infinity();
      continue;
    }
    ranges_m[k] = h->range_m;
    if (h->mesh < textureless_mesh_.size() && textureless_mesh_[h->mesh]) valid[k] = 0;
  }
}

void IdealSphereSensor::FlowAndNoise(const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng,
                                     IdealSphereMeasurement* m) const {
  const Eigen::Vector3d v_S = params_.R_BS.transpose() * v_WB_B;
  for (std::size_t k = 0; k < rays_S_.size(); ++k) {
    if (!m->flow.valid[k]) continue;
    m->flow.flow_B[k] = vision::TranslationalFlow(rays_S_[k], m->ranges_m[k], v_S);
  }
  m->noise_sigma_rad_per_s =
      AddSphereFlowNoise(m->flow, params_.noise_sigma_rad_per_s, params_.noise_rel, rng, rays_S_);
}

IdealSphereMeasurement IdealSphereSensor::Measure(const Eigen::Matrix3d& R_WB,
                                                  const Eigen::Vector3d& p_WB,
                                                  const Eigen::Vector3d& v_WB_B,
                                                  std::mt19937_64& rng) const {
  IdealSphereMeasurement m;
  MeasureInto(R_WB, p_WB, v_WB_B, rng, &m);
  m.scratch_dirs_W = {};
  m.scratch_hits = {};
  return m;
}

void IdealSphereSensor::MeasureInto(const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                                    const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng,
                                    IdealSphereMeasurement* m) const {
  Prepare(m);
  const std::size_t n = grid_.size();
  m->scratch_dirs_W.resize(n);
  Directions_W(R_WB, m->scratch_dirs_W.data());
  Cast(p_WB, m->scratch_dirs_W, m->ranges_m, m->flow.valid, &m->scratch_hits);
  FlowAndNoise(v_WB_B, rng, m);
}

void IdealSphereSensor::MeasureBoth(const IdealSphereSensor& a, const IdealSphereSensor& b,
                                    const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& p_WB,
                                    const Eigen::Vector3d& v_WB_B, std::mt19937_64& rng,
                                    IdealSphereMeasurement* out_a, IdealSphereMeasurement* out_b) {
  if (a.scene_ != b.scene_) {
    throw std::invalid_argument("ideal sphere sensor: MeasureBoth needs two sensors on one scene");
  }
  a.Prepare(out_a);
  b.Prepare(out_b);
  const std::size_t na = a.grid_.size(), nb = b.grid_.size();
  // One buffer for both grids' rays and ranges, so that one call casts them all.
  std::vector<Eigen::Vector3f>& dirs = out_a->scratch_dirs_W;
  dirs.resize(na + nb);
  a.Directions_W(R_WB, dirs.data());
  b.Directions_W(R_WB, dirs.data() + na);
  thread_local std::vector<float> ranges;
  thread_local std::vector<std::uint8_t> valid;
  ranges.resize(na + nb);
  valid.assign(na + nb, 1);
  a.Cast(p_WB, dirs, ranges, valid, &out_a->scratch_hits);  // a and b share the scene
  std::copy(ranges.begin(), ranges.begin() + na, out_a->ranges_m.begin());
  std::copy(ranges.begin() + na, ranges.end(), out_b->ranges_m.begin());
  std::copy(valid.begin(), valid.begin() + na, out_a->flow.valid.begin());
  std::copy(valid.begin() + na, valid.end(), out_b->flow.valid.begin());
  a.FlowAndNoise(v_WB_B, rng, out_a);
  b.FlowAndNoise(v_WB_B, rng, out_b);
}

}  // namespace wallflow::render
