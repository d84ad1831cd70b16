#include "apps/sim/rendered_sensor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>
#include <stdexcept>
#include <string>

#include "vision/flow_estimator.h"

namespace wallflow::loop {
namespace {
double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// The first and last image rows any in-view tap of the circle reads with a
/// nonzero weight ({0, height - 1} if none).
std::pair<int, int> RowsRead(const vision::CircleResampler& r, int width, int height) {
  int first = height, last = -1;
  const std::size_t n = r.params().bearings, k = r.samples_per_bearing();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < k; ++j) {
      const vision::BilinearTaps& t = r.taps(i, j);
      if (!t.in_view) continue;
      for (int q = 0; q < 4; ++q) {
        if (!(t.weight[q] > 0.0f)) continue;
        const int row = t.index[q] / width;
        first = std::min(first, row);
        last = std::max(last, row);
      }
    }
  }
  if (last < 0) return {0, height - 1};
  return {first, last};
}
}  // namespace

RenderedSensor2D::RenderedSensor2D(const render::Scene& scene, const RenderedSensorParams& params)
    : params_(params), rig_{vision::CameraModel::Parse(params.camera), params.R_BC} {
  const Eigen::Matrix3d should_be_identity = rig_.R_BC.transpose() * rig_.R_BC;
  if (!rig_.R_BC.allFinite() || !should_be_identity.isIdentity(1e-9) || rig_.R_BC.determinant() < 0) {
    throw std::invalid_argument("rendered sensor: R_BC is not a rotation");
  }
  renderer_ = std::make_unique<render::Renderer>(scene, rig_, params_.render);
  resampler_ = std::make_unique<vision::CircleResampler>(rig_, params_.circle);
  vision::CameraFlowParams flow_params = params_.camera_flow;
  const double n0 = flow_params.validity.noise_grey_levels, n1 = params_.image_noise_grey_levels;
  flow_params.validity.noise_grey_levels = std::sqrt(n0 * n0 + n1 * n1);
  auto estimator = vision::MakeFlowEstimator(params_.flow_method, {params_.flow_threads}, params_.dis);
  if (params_.flow_row_margin_px >= 0) {
    const auto [first, last] = RowsRead(*resampler_, rig_.model.width(), rig_.model.height());
    const int h = rig_.model.height(), min_rows = estimator->min_side_px();
    int begin = std::max(0, first - params_.flow_row_margin_px);
    int end = std::min(h, last + 1 + params_.flow_row_margin_px);
    // At least the estimator's minimum, grown symmetrically where the image allows.
    while (end - begin < min_rows && (begin > 0 || end < h)) {
      if (begin > 0) --begin;
      if (end - begin < min_rows && end < h) ++end;
    }
    flow_params.row_begin = begin;
    flow_params.row_end = end;
  }
  camera_flow_ = std::make_unique<vision::CameraFlow>(rig_.model, std::move(estimator), flow_params);
  image_noise_ = std::make_unique<vision::ImageNoise>(params_.image_noise_grey_levels, params_.seed);
  // A distinct stream for the gyro, derived from the same seed.
  gyro_ = std::make_unique<vision::GyroModel>(params_.gyro_noise_rad_per_s,
                                              params_.gyro_bias_rad_per_s,
                                              params_.seed ^ 0x9e3779b97f4a7c15ULL);
}

RenderedSensor2D::~RenderedSensor2D() = default;
RenderedSensor2D::RenderedSensor2D(RenderedSensor2D&&) noexcept = default;

Eigen::Isometry3d RenderedSensor2D::MovedPose(const Eigen::Isometry3d& X_WB0,
                                              const Eigen::Vector3d& v_WB_B,
                                              const Eigen::Vector3d& w_WB_B, double dt_s) {
  Eigen::Isometry3d X_WB1 = X_WB0;
  const double angle = w_WB_B.norm() * dt_s;
  Eigen::Matrix3d R_B0B1 = Eigen::Matrix3d::Identity();
  if (angle != 0.0) R_B0B1 = Eigen::AngleAxisd(angle, w_WB_B.normalized()).toRotationMatrix();
  X_WB1.linear() = X_WB0.linear() * R_B0B1;
  X_WB1.translation() = X_WB0.translation() + X_WB0.linear() * v_WB_B * dt_s;
  return X_WB1;
}

render::RenderedFrame RenderedSensor2D::RenderNoisy(const Eigen::Isometry3d& X_WB, double* ms) {
  const auto t0 = std::chrono::steady_clock::now();
  render::RenderedFrame f = renderer_->Render(X_WB);
  if (params_.image_noise_grey_levels > 0.0) f.grey = image_noise_->Apply(f.grey);
  *ms += MsSince(t0);
  return f;
}

control::CircleFlow RenderedSensor2D::Resample(const vision::PixelFlow& flow,
                                               const Eigen::Vector3d& gyro_w_WB_B, double dt_s) const {
  return resampler_->Resample(flow, dt_s, gyro_w_WB_B);
}

void RenderedSensor2D::EstimateFromFrames(const Eigen::Vector3d& w_WB_B, double dt_s,
                                          RenderedMeasurement* m) {
  auto t0 = std::chrono::steady_clock::now();
  m->pixel_flow = camera_flow_->Estimate(m->frame0.grey, m->frame1.grey);
  m->flow_ms = MsSince(t0);
  m->gyro_w_WB_B = gyro_->Measure(w_WB_B);
  t0 = std::chrono::steady_clock::now();
  m->flow = Resample(m->pixel_flow, m->gyro_w_WB_B, dt_s);
  m->resample_ms = MsSince(t0);
}

RenderedMeasurement RenderedSensor2D::Measure(const Eigen::Isometry3d& X_WB0,
                                              const Eigen::Isometry3d& X_WB1,
                                              const Eigen::Vector3d& w_WB_B, double dt_s) {
  if (!(dt_s > 0.0)) throw std::invalid_argument("rendered sensor: dt must be > 0 s, got " + std::to_string(dt_s));
  RenderedMeasurement m;
  m.frame0 = RenderNoisy(X_WB0, &m.render_ms);
  m.frame1 = RenderNoisy(X_WB1, &m.render_ms);
  EstimateFromFrames(w_WB_B, dt_s, &m);
  return m;
}

std::optional<RenderedMeasurement> RenderedSensor2D::Step(const Eigen::Isometry3d& X_WB,
                                                          const Eigen::Vector3d& w_WB_B, double dt_s) {
  if (!(dt_s > 0.0)) throw std::invalid_argument("rendered sensor: dt must be > 0 s, got " + std::to_string(dt_s));
  RenderedMeasurement m;
  render::RenderedFrame current = RenderNoisy(X_WB, &m.render_ms);
  if (!previous_) {
    previous_ = std::move(current);
    return std::nullopt;
  }
  m.frame0 = std::move(*previous_);
  m.frame1 = current;
  previous_ = std::move(current);
  EstimateFromFrames(w_WB_B, dt_s, &m);
  return m;
}

}  // namespace wallflow::loop
