#include "vision/resampling.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "control/frames.h"
#include "vision/derotation.h"

namespace wallflow::vision {

BilinearTaps MakeBilinearTaps(const Eigen::Vector2d& uv, int width, int height, bool wraps) {
  BilinearTaps t;
  t.uv = uv;
  t.in_view = true;
  // Pixel centres at integer + 0.5: index coordinates are uv - 0.5.
  const double x = uv.x() - 0.5, y = uv.y() - 0.5;
  const double x0f = std::floor(x), y0f = std::floor(y);
  const double ax = x - x0f, ay = y - y0f;
  const int x0 = int(x0f), y0 = int(y0f);
  const int xs[2] = {x0, x0 + 1}, ys[2] = {y0, y0 + 1};
  const double wx[2] = {1 - ax, ax}, wy[2] = {1 - ay, ay};
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      int col = xs[i];
      const int row = ys[j];
      if (wraps) col = ((col % width) + width) % width;
      const int k = 2 * j + i;
      if (col < 0 || col >= width || row < 0 || row >= height) {
        t.index[k] = 0;
        t.weight[k] = 0.0f;
        continue;
      }
      t.index[k] = row * width + col;
      t.weight[k] = float(wx[i] * wy[j]);
    }
  }
  return t;
}

namespace {

void CheckSupport(double min_support, const char* who) {
  if (!(min_support > 0.0 && min_support <= 1.0)) {
    throw std::invalid_argument(std::string(who) + ": min_support must be in (0, 1], got " +
                                std::to_string(min_support));
  }
}

void CheckFlow(const PixelFlow& flow, const CameraModel& cam, double dt_s, const char* who) {
  if (flow.flow_px_per_frame.type() != CV_32FC2 || flow.valid.type() != CV_8UC1 ||
      flow.valid.size() != flow.size()) {
    throw std::invalid_argument(std::string(who) + ": flow must be CV_32FC2 with a CV_8UC1 mask");
  }
  if (flow.width() != cam.width() || flow.height() != cam.height()) {
    throw std::invalid_argument(std::string(who) + ": flow is " + std::to_string(flow.width()) +
                                "x" + std::to_string(flow.height()) + " but camera " +
                                cam.spec() + " is " + std::to_string(cam.width()) + "x" +
                                std::to_string(cam.height()));
  }
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
    throw std::invalid_argument(std::string(who) + ": dt must be > 0 s, got " +
                                std::to_string(dt_s));
  }
}

/// Validity-aware bilinear gather of the flow at one precomputed point.
std::optional<Eigen::Vector2d> Gather(const BilinearTaps& t, const cv::Vec2f* flow,
                                      const std::uint8_t* valid, double min_support) {
  if (!t.in_view) return std::nullopt;
  double support = 0.0, u = 0.0, v = 0.0;
  for (int k = 0; k < 4; ++k) {
    if (t.weight[k] == 0.0f || !valid[t.index[k]]) continue;
    const cv::Vec2f& f = flow[t.index[k]];
    support += t.weight[k];
    u += t.weight[k] * f[0];
    v += t.weight[k] * f[1];
  }
  if (support < min_support) return std::nullopt;
  return Eigen::Vector2d(u / support, v / support);
}

/// The derotated ray in body frame B0 of the point seen at uv + f in frame 1.
std::optional<Eigen::Vector3d> EndRay_B0(const CameraRig& rig, const Eigen::Matrix3d& R_BC0C1,
                                         const Eigen::Vector2d& uv, const Eigen::Vector2d& f) {
  const auto g1_C1 = rig.model.PixelToRay(uv + f);
  if (!g1_C1) return std::nullopt;
  return R_BC0C1 * *g1_C1;
}

struct Contiguous {
  cv::Mat flow, valid;
  explicit Contiguous(const PixelFlow& f)
      : flow(f.flow_px_per_frame.isContinuous() ? f.flow_px_per_frame
                                                : f.flow_px_per_frame.clone()),
        valid(f.valid.isContinuous() ? f.valid : f.valid.clone()) {}
};

}  // namespace

CircleResampler::CircleResampler(const CameraRig& rig, const CircleResamplerParams& params)
    : rig_(rig), params_(params) {
  const control::BearingGrid grid(params_.bearings);  // throws on a bad count
  if (params_.band_rows < 1) {
    throw std::invalid_argument("circle resampler: band_rows must be >= 1, got " +
                                std::to_string(params_.band_rows));
  }
  if (params_.azimuth_subsamples < 1) {
    throw std::invalid_argument("circle resampler: azimuth_subsamples must be >= 1, got " +
                                std::to_string(params_.azimuth_subsamples));
  }
  if (!(params_.band_half_height_rad >= 0.0 && params_.band_half_height_rad < kPi / 2)) {
    throw std::invalid_argument("circle resampler: band half height must be in [0, pi/2) rad, got " +
                                std::to_string(params_.band_half_height_rad));
  }
  if (!(params_.min_band_fraction > 0.0 && params_.min_band_fraction <= 1.0)) {
    throw std::invalid_argument("circle resampler: min_band_fraction must be in (0, 1], got " +
                                std::to_string(params_.min_band_fraction));
  }
  CheckSupport(params_.min_support, "circle resampler");
  const CameraModel& cam = rig_.model;
  const Eigen::Matrix3d R_CB = rig_.R_BC.transpose();
  const int rows = params_.band_rows, subs = params_.azimuth_subsamples;
  per_bearing_ = std::size_t(rows) * std::size_t(subs);
  taps_.reserve(grid.size() * per_bearing_);
  alpha0_rad_.reserve(grid.size() * per_bearing_);
  for (std::size_t i = 0; i < grid.size(); ++i) {
    for (int k = 0; k < rows; ++k) {
      const double beta = rows == 1 ? 0.0
                                    : params_.band_half_height_rad * (2.0 * k / (rows - 1) - 1.0);
      for (int s = 0; s < subs; ++s) {
        const double alpha = grid.alpha_rad(i) + grid.step_rad() * ((s + 0.5) / subs - 0.5);
        const auto uv = cam.RayToPixel(R_CB * RayFromAzimuthElevation(alpha, beta));
        BilinearTaps t;
        if (uv) t = MakeBilinearTaps(*uv, cam.width(), cam.height(), cam.wraps_horizontally());
        taps_.push_back(t);
        alpha0_rad_.push_back(alpha);
      }
    }
  }
}

template <typename Span>
control::CircleFlow CircleResampler::ResampleWith(const PixelFlow& flow, double dt_s, const Span& span) const {
  CheckFlow(flow, rig_.model, dt_s, "circle resampler");
  const Contiguous data(flow);
  const auto* f = data.flow.ptr<cv::Vec2f>(0);
  const auto* v = data.valid.ptr<std::uint8_t>(0);
  control::CircleFlow out(params_.bearings);
  const std::size_t need =
      std::size_t(std::ceil(params_.min_band_fraction * double(per_bearing_) - 1e-9));
  Eigen::Matrix3d R_BC0C1;
  double length_s = dt_s;
  for (std::size_t i = 0; i < out.size(); ++i) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < per_bearing_; ++k) {
      const std::size_t idx = i * per_bearing_ + k;
      const BilinearTaps& t = taps_[idx];
      const auto fk = Gather(t, f, v, params_.min_support);
      if (!fk) continue;
      span(t.uv, *fk, &R_BC0C1, &length_s);
      const auto g1_B0 = EndRay_B0(rig_, R_BC0C1, t.uv, *fk);
      if (!g1_B0 || std::hypot(g1_B0->x(), g1_B0->y()) == 0.0) continue;
      const double d_alpha = WrapPi(std::atan2(g1_B0->y(), g1_B0->x()) - alpha0_rad_[idx]);
      // Each sample's rate, in units of the pair's interval (exactly d_alpha for
      // a global shutter, whose spans are all dt_s long).
      sum += length_s == dt_s ? d_alpha : d_alpha * (dt_s / length_s);
      ++n;
    }
    const bool ok = n > 0 && n >= need;
    out.valid[i] = ok ? 1 : 0;
    out.flow_rad_per_s[i] = ok ? sum / (double(n) * dt_s) : 0.0;
  }
  return out;
}

control::CircleFlow CircleResampler::Resample(const PixelFlow& flow, double dt_s,
                                              const Eigen::Vector3d& w_WB_B) const {
  // Rotation taking C1 rays to B0: R_BC R_C0C1.
  const Eigen::Matrix3d R_BC0C1 = rig_.R_BC * RotationC1C0(rig_.R_BC, w_WB_B, dt_s).transpose();
  return ResampleWith(flow, dt_s, [&](const Eigen::Vector2d&, const Eigen::Vector2d&, Eigen::Matrix3d* R,
                                      double* length_s) {
    *R = R_BC0C1;
    *length_s = dt_s;
  });
}

control::CircleFlow CircleResampler::Resample(const PixelFlow& flow, double dt_s,
                                              const RollingShutter& shutter) const {
  CheckFlow(flow, rig_.model, dt_s, "circle resampler");
  if (!(shutter.readout_s >= 0.0 && shutter.readout_s < dt_s)) {
    throw std::invalid_argument("circle resampler: the rolling shutter's readout must be in [0, dt = " +
                                std::to_string(dt_s) + ") s, got " + std::to_string(shutter.readout_s));
  }
  if (!shutter.rate_B) throw std::invalid_argument("circle resampler: a rolling shutter needs rate_B");
  const double per_row_s = shutter.readout_s / rig_.model.height();
  const double middle = 0.5 * rig_.model.height();
  return ResampleWith(flow, dt_s, [&](const Eigen::Vector2d& uv, const Eigen::Vector2d& f, Eigen::Matrix3d* R,
                                      double* length_s) {
    // A flow that ends outside the image (or nowhere: not finite) has no row
    // there: its span is kept within the frame's readout (such a sample then
    // has no ray and is dropped).
    const double end = uv.y() + f.y();
    const double end_row = std::isfinite(end) ? std::clamp(end, 0.0, 2.0 * middle) : uv.y();
    const double a = (uv.y() - middle) * per_row_s;
    const double b = dt_s + (end_row - middle) * per_row_s;
    *length_s = b - a;
    *R = rig_.R_BC * RotationC1C0(rig_.R_BC, shutter.rate_B(a, b), b - a).transpose();
  });
}

SphereResampler::SphereResampler(const CameraRig& rig, const SphereResamplerParams& params)
    : rig_(rig), params_(params) {
  const control::SphereGrid grid(params_.n_azimuth, params_.n_elevation);  // throws on bad counts
  CheckSupport(params_.min_support, "sphere resampler");
  const CameraModel& cam = rig_.model;
  const Eigen::Matrix3d R_CB = rig_.R_BC.transpose();
  taps_.resize(grid.size());
  for (std::size_t j = 0; j < grid.n_elevation(); ++j) {
    for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
      const auto uv = cam.RayToPixel(R_CB * grid.ray_B(i, j));
      if (uv) {
        taps_[grid.index(i, j)] =
            MakeBilinearTaps(*uv, cam.width(), cam.height(), cam.wraps_horizontally());
      }
    }
  }
}

control::SphereFlow SphereResampler::Resample(const PixelFlow& flow, double dt_s,
                                              const Eigen::Vector3d& w_WB_B) const {
  CheckFlow(flow, rig_.model, dt_s, "sphere resampler");
  const Contiguous data(flow);
  const auto* f = data.flow.ptr<cv::Vec2f>(0);
  const auto* v = data.valid.ptr<std::uint8_t>(0);
  const Eigen::Matrix3d R_BC0C1 = rig_.R_BC * RotationC1C0(rig_.R_BC, w_WB_B, dt_s).transpose();
  control::SphereFlow out(params_.n_azimuth, params_.n_elevation);
  for (std::size_t j = 0; j < out.grid.n_elevation(); ++j) {
    for (std::size_t i = 0; i < out.grid.n_azimuth(); ++i) {
      const std::size_t idx = out.grid.index(i, j);
      out.valid[idx] = 0;
      const BilinearTaps& t = taps_[idx];
      const auto fk = Gather(t, f, v, params_.min_support);
      if (!fk) continue;
      const auto g1 = EndRay_B0(rig_, R_BC0C1, t.uv, *fk);
      if (!g1) continue;
      const Eigen::Vector3d g0 = out.grid.ray_B(i, j);
      // Log map on the sphere: the tangent at g0 towards g1 with length equal to
      // the angle between them; exact for motion along a great circle.
      const Eigen::Vector3d perp = *g1 - g0.dot(*g1) * g0;
      const double s = perp.norm();
      const double angle = std::atan2(s, g0.dot(*g1));
      out.flow_B[idx] = s > 0.0 ? Eigen::Vector3d(perp * (angle / (s * dt_s)))
                                : Eigen::Vector3d::Zero();
      out.valid[idx] = 1;
    }
  }
  return out;
}

}  // namespace wallflow::vision
