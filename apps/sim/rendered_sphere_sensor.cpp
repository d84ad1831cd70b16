#include "apps/sim/rendered_sphere_sensor.h"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <stdexcept>

#include "render/ideal_sensor.h"
#include "render/ideal_sphere_sensor.h"
#include "control/terrain_follower.h"

namespace wallflow::loop {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

RenderedSensorParams CameraParams(const RenderedSphereSensorParams& p) {
  RenderedSensorParams c;
  c.camera = p.camera;
  c.R_BC = p.R_BC;
  c.flow_method = p.flow_method;
  c.flow_threads = p.flow_threads;
  c.image_noise_grey_levels = p.image_noise_grey_levels;
  c.gyro_noise_rad_per_s = p.gyro_noise_rad_per_s;
  c.gyro_bias_rad_per_s = p.gyro_bias_rad_per_s;
  c.seed = p.seed;
  // The 2D sensor's circle output is not used here: the cheapest valid circle; the
  // sphere reads the whole image and both flow components.
  c.circle = vision::CircleResamplerParams{4, 0.0, 1, 1, 0.75, 0.5};
  c.flow_row_margin_px = -1;
  c.dis = p.dis;
  c.camera_flow = {};
  c.camera_flow.validity = p.validity;
  c.camera_flow.texture_scale = p.texture_scale;
  return c;
}

/// Fills runs of at most max_run invalid samples in each grid column (see the header).
void FillElevationGaps(control::SphereFlow* f, std::size_t max_run) {
  if (max_run == 0) return;
  const control::SphereGrid& g = f->grid;
  const std::size_t ne = g.n_elevation();
  for (std::size_t i = 0; i < g.n_azimuth(); ++i) {
    std::size_t j = 0;
    while (j < ne) {
      if (f->valid[g.index(i, j)]) {
        ++j;
        continue;
      }
      std::size_t end = j;  // [j, end) is the invalid run
      while (end < ne && !f->valid[g.index(i, end)]) ++end;
      const bool has_lo = j > 0, has_hi = end < ne;
      if (end - j <= max_run && (has_lo || has_hi)) {
        const Eigen::Vector3d lo = has_lo ? f->flow_B[g.index(i, j - 1)] : f->flow_B[g.index(i, end)];
        const Eigen::Vector3d hi = has_hi ? f->flow_B[g.index(i, end)] : lo;
        const double span = static_cast<double>(end - j + 1);
        for (std::size_t m = j; m < end; ++m) {
          const double t = static_cast<double>(m - j + 1) / span;
          const Eigen::Vector3d v = (1 - t) * lo + t * hi;
          const Eigen::Vector3d ray = g.ray_B(i, m);
          f->flow_B[g.index(i, m)] = v - v.dot(ray) * ray;
          f->valid[g.index(i, m)] = 1;
        }
      }
      j = end;
    }
  }
}

const RenderedSphereSensorParams& Checked(const RenderedSphereSensorParams& p) {
  if (!(p.max_gap_fraction >= 0.0 && p.max_gap_fraction < 1.0)) {
    throw std::invalid_argument(
        fmt::format("rendered sphere sensor: max gap fraction must be in [0, 1), got {}", p.max_gap_fraction));
  }
  render::ValidateFlowNoise(p.flow_noise_rad_per_s, p.flow_noise_rel);
  if (p.flow_threads < 1) {
    throw std::invalid_argument(fmt::format("--flow-threads: must be >= 1, got {}", p.flow_threads));
  }
  return p;
}

}  // namespace

RenderedSphereSensor::RenderedSphereSensor(const render::Scene& scene,
                                           const RenderedSphereSensorParams& params)
    : params_(Checked(params)),
      camera_(scene, CameraParams(params)),
      rig_(camera_.rig()),
      grid_B_(MakeGrid(Eigen::Matrix3d::Identity())),
      grid_P_(MakeGrid(control::PitchFrame_R_BP())),
      flow_B_(params.n_azimuth, params.n_elevation),
      flow_P_(params.n_azimuth, params.n_elevation) {
  // Before the first measurement nothing is measured.
  std::fill(flow_B_.valid.begin(), flow_B_.valid.end(), std::uint8_t{0});
  std::fill(flow_P_.valid.begin(), flow_P_.valid.end(), std::uint8_t{0});
}

RenderedSphereSensor::Grid RenderedSphereSensor::MakeGrid(const Eigen::Matrix3d& R_BS) const {
  // The resampler's "body" is S: the camera sits in S at R_SC = R_SB R_BC, and a body
  // rate w_B is w_S = R_SB w_B (applied by the caller).
  const vision::CameraRig rig_S{rig_.model, R_BS.transpose() * rig_.R_BC};
  vision::SphereResamplerParams rp;
  rp.n_azimuth = params_.n_azimuth;
  rp.n_elevation = params_.n_elevation;
  rp.min_support = params_.min_support;
  Grid g{vision::SphereResampler(rig_S, rp), {}};
  const control::SphereGrid grid(params_.n_azimuth, params_.n_elevation);
  const Eigen::Matrix3d R_CS = rig_S.R_BC.transpose();
  g.taps.resize(grid.size());
  for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
      const auto uv = rig_.model.RayToPixel(R_CS * grid.ray_B(i, j));
      if (uv) {
        g.taps[grid.index(i, j)] = vision::MakeBilinearTaps(
            *uv, rig_.model.width(), rig_.model.height(), rig_.model.wraps_horizontally());
      }
    }
  }
  return g;
}

void RenderedSphereSensor::Resample(bool want_B, bool want_P) {
  const auto t0 = std::chrono::steady_clock::now();
  const RenderedMeasurement& m = *last_;
  const double dt_s = last_dt_s_;
  const auto apply = [&](const Grid& g, const Eigen::Matrix3d& R_BS, control::SphereFlow* out) {
    *out = g.resampler.Resample(m.pixel_flow, dt_s, R_BS.transpose() * m.gyro_w_WB_B);
    const auto max_run = static_cast<std::size_t>(
        std::floor(params_.max_gap_fraction * static_cast<double>(params_.n_elevation)));
    if (!params_.sky_is_zero_flow) return FillElevationGaps(out, max_run);
    const float* depth = m.frame0.depth_m.ptr<float>(0);
    for (std::size_t k = 0; k < g.taps.size(); ++k) {
      const vision::BilinearTaps& t = g.taps[k];
      if (!t.in_view) continue;
      bool sky = true;
      for (int q = 0; q < 4 && sky; ++q) {
        if (t.weight[q] > 0.0f && std::isfinite(depth[t.index[q]])) sky = false;
      }
      if (sky) {
        out->flow_B[k].setZero();
        out->valid[k] = 1;
      }
    }
    FillElevationGaps(out, max_run);
  };
  if (want_B) apply(grid_B_, Eigen::Matrix3d::Identity(), &flow_B_);
  if (want_P) apply(grid_P_, control::PitchFrame_R_BP(), &flow_P_);
  times_.resample_ms += MsSince(t0);
}

void RenderedSphereSensor::MeasureBetween(const Eigen::Isometry3d& X_WB0,
                                          const Eigen::Isometry3d& X_WB1,
                                          const Eigen::Vector3d& w_WB_B, double dt_s) {
  last_ = camera_.Measure(X_WB0, X_WB1, w_WB_B, dt_s);
  last_dt_s_ = dt_s;
  times_.render_ms += last_->render_ms;
  times_.flow_ms += last_->flow_ms;
  times_.resample_ms += last_->resample_ms;
  Resample(true, true);
}

void RenderedSphereSensor::Measure(const SphereSensorInput3D& in, std::mt19937_64& rng) {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.linear() = in.R_WB;
  X_WB.translation() = in.p_WB;
  if (!primed_) {
    Eigen::Isometry3d X_prev = X_WB;
    X_prev.translation() -= in.R_WB * in.v_WB_B * in.dt_s;
    (void)camera_.Step(X_prev, Eigen::Vector3d::Zero(), in.dt_s);
    primed_ = true;
  }
  last_ = camera_.Step(X_WB, in.w_WB_B, in.dt_s);
  if (!last_) throw std::logic_error("rendered sphere sensor: primed camera returned no flow");
  last_dt_s_ = in.dt_s;
  times_.render_ms += last_->render_ms;
  times_.flow_ms += last_->flow_ms;
  times_.resample_ms += last_->resample_ms;
  Resample(in.want_B, in.want_P);
  if (in.want_B) render::AddSphereFlowNoise(flow_B_, params_.flow_noise_rad_per_s, params_.flow_noise_rel, rng);
  if (in.want_P) render::AddSphereFlowNoise(flow_P_, params_.flow_noise_rad_per_s, params_.flow_noise_rel, rng);
}

}  // namespace wallflow::loop
