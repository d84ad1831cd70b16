#include "vision/validity.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace wallflow::vision {

cv::Mat PredictedFlowSd(const cv::Mat& grey, const ValidityParams& params, const TextureScale& scale) {
  if (grey.empty() || grey.type() != CV_8UC1) {
    throw std::invalid_argument("texture mask: image must be 8-bit grey (CV_8UC1)");
  }
  if (scale.level < 0 || scale.level > 8 || scale.patch_px < 2) {
    throw std::invalid_argument("texture mask: scale level must be in [0, 8] and patch >= 2 px, got level " +
                                std::to_string(scale.level) + ", patch " + std::to_string(scale.patch_px));
  }
  if (!(params.noise_grey_levels >= 0.0) || !std::isfinite(params.noise_grey_levels)) {
    throw std::invalid_argument("texture mask: noise must be finite and >= 0 grey levels, got " +
                                std::to_string(params.noise_grey_levels));
  }
  if (!(params.min_local_snr >= 0.0)) {
    throw std::invalid_argument("texture mask: min local snr must be >= 0, got " +
                                std::to_string(params.min_local_snr));
  }
  if (!(params.max_flow_sd_px > 0.0)) {
    throw std::invalid_argument("texture mask: max flow sd must be > 0 px, got " +
                                std::to_string(params.max_flow_sd_px));
  }
  // The level DIS matches at: the image shrunk by 2^level with pixel-area averaging
  // (OpenCV's DIS: rows >> level, cols >> level, INTER_AREA), kept in float: the
  // texture's signal; the level's own rounding is counted as noise below.
  const int f = 1 << scale.level;
  const cv::Size level_size(std::max(1, grey.cols / f), std::max(1, grey.rows / f));
  cv::Mat level;
  grey.convertTo(level, CV_32F);
  if (scale.level > 0) cv::resize(level, level, level_size, 0.0, 0.0, cv::INTER_AREA);
  cv::Mat gx, gy;
  cv::Sobel(level, gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0.0, cv::BORDER_REFLECT101);
  cv::Sobel(level, gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0.0, cv::BORDER_REFLECT101);
  const cv::Size patch(scale.patch_px, scale.patch_px);
  const auto patch_sum = [&](const cv::Mat& a) {
    cv::Mat s;
    cv::boxFilter(a, s, CV_32F, patch, cv::Point(-1, -1), false, cv::BORDER_REFLECT101);
    return s;
  };
  cv::Mat sxx = patch_sum(gx.mul(gx)), sxy = patch_sum(gx.mul(gy)), syy = patch_sum(gy.mul(gy));
  if (scale.zero_mean) {
    // Mean-normalised matching sees the gradient minus its patch mean.
    const cv::Mat sx = patch_sum(gx), sy = patch_sum(gy);
    const float inv_n = 1.0f / float(scale.patch_px * scale.patch_px);
    sxx -= sx.mul(sx) * inv_n;
    sxy -= sx.mul(sy) * inv_n;
    syy -= sy.mul(sy) * inv_n;
  }
  const double noise_level = params.noise_grey_levels / f;
  const double sigma_level = std::sqrt(noise_level * noise_level + 1.0 / 12.0);
  // Flatness: gx^2 + gy^2 over the 3 x 3 neighbourhood. Noise of variance s^2 gives
  // each of gx, gy (Sobel / 8: squared weights sum to 12 / 64) a variance of
  // 0.1875 s^2, so 9 x 2 x 0.1875 s^2 on average over the neighbourhood.
  cv::Mat local;
  if (params.min_local_snr > 0.0) {
    cv::boxFilter(gx.mul(gx) + gy.mul(gy), local, CV_32F, cv::Size(3, 3), cv::Point(-1, -1), false,
                  cv::BORDER_REFLECT101);
  }
  const double min_local = params.min_local_snr * 3.375 * sigma_level * sigma_level;
  cv::Mat sd_level(level.size(), CV_32FC1);
  const float inf = std::numeric_limits<float>::infinity();
  for (int r = 0; r < level.rows; ++r) {
    const float* xx = sxx.ptr<float>(r);
    const float* xy = sxy.ptr<float>(r);
    const float* yy = syy.ptr<float>(r);
    const float* loc = local.empty() ? nullptr : local.ptr<float>(r);
    float* out = sd_level.ptr<float>(r);
    for (int c = 0; c < level.cols; ++c) {
      if (loc && !(double(loc[c]) >= min_local)) {
        out[c] = inf;
        continue;
      }
      double info;
      if (params.aperture == TextureAperture::kHorizontal) {
        // Information on the horizontal displacement with the vertical one unknown
        // (the Schur complement); a tiny floor on Syy keeps a purely horizontal
        // gradient (vertical stripes) at its full Sxx.
        info = double(xx[c]) - double(xy[c]) * double(xy[c]) / (double(yy[c]) + 1e-6);
      } else {
        const double half_tr = 0.5 * (double(xx[c]) + double(yy[c]));
        const double half_diff = 0.5 * (double(xx[c]) - double(yy[c]));
        info = half_tr - std::sqrt(half_diff * half_diff + double(xy[c]) * double(xy[c]));
      }
      out[c] = info > 0.0 ? float(f * sigma_level / std::sqrt(info)) : inf;
    }
  }
  if (scale.level == 0) return sd_level;
  // Back to full resolution: each level pixel stands for the 2^level x 2^level
  // pixels it averaged; pixels beyond the last whole block take the nearest one.
  cv::Mat sd(grey.size(), CV_32FC1);
  for (int r = 0; r < grey.rows; ++r) {
    const float* src = sd_level.ptr<float>(std::min(r / f, level.rows - 1));
    float* out = sd.ptr<float>(r);
    for (int c = 0; c < grey.cols; ++c) out[c] = src[std::min(c / f, level.cols - 1)];
  }
  return sd;
}

cv::Mat TextureMask(const cv::Mat& grey, const ValidityParams& params, const TextureScale& scale,
                    const cv::Mat& flow_px) {
  if (!(params.max_flow_sd_rel >= 0.0) || !std::isfinite(params.max_flow_sd_rel)) {
    throw std::invalid_argument("texture mask: max relative flow sd must be finite and >= 0, got " +
                                std::to_string(params.max_flow_sd_rel));
  }
  if (!flow_px.empty() && (flow_px.type() != CV_32FC2 || flow_px.size() != grey.size())) {
    throw std::invalid_argument("texture mask: the flow must be CV_32FC2 of the image's size");
  }
  const cv::Mat sd = PredictedFlowSd(grey, params, scale);
  cv::Mat mask;
  if (flow_px.empty() || params.max_flow_sd_rel == 0.0) {
    cv::compare(sd, params.max_flow_sd_px, mask, cv::CMP_LE);
    return mask;
  }
  mask.create(grey.size(), CV_8UC1);
  const auto abs_bound = static_cast<float>(params.max_flow_sd_px);
  const auto rel = static_cast<float>(params.max_flow_sd_rel);
  for (int r = 0; r < grey.rows; ++r) {
    const float* s = sd.ptr<float>(r);
    const cv::Vec2f* f = flow_px.ptr<cv::Vec2f>(r);
    std::uint8_t* m = mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < grey.cols; ++c) {
      // A NaN flow leaves the absolute bound alone (the comparison is false).
      const bool ok = s[c] <= abs_bound || s[c] <= rel * std::hypot(f[c][0], f[c][1]);
      m[c] = ok ? 255 : 0;
    }
  }
  return mask;
}

cv::Mat ForwardBackwardMask(const cv::Mat& forward_px, const cv::Mat& backward_px, double max_px) {
  if (forward_px.type() != CV_32FC2 || backward_px.type() != CV_32FC2 ||
      forward_px.size() != backward_px.size()) {
    throw std::invalid_argument("forward-backward mask: flows must be CV_32FC2 of one size");
  }
  const int w = forward_px.cols, h = forward_px.rows;
  cv::Mat mask(forward_px.size(), CV_8UC1, cv::Scalar(0));
  const double max_sq = max_px * max_px;
  for (int r = 0; r < h; ++r) {
    const auto* f = forward_px.ptr<cv::Vec2f>(r);
    auto* m = mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < w; ++c) {
      // Flow is defined at pixel centres; in index coordinates the end point is
      // simply (c + du, r + dv).
      const double x = c + double(f[c][0]), y = r + double(f[c][1]);
      if (!(x >= 0.0 && y >= 0.0 && x <= w - 1 && y <= h - 1)) continue;
      const int x0 = std::min(int(x), w - 2 < 0 ? 0 : w - 2);
      const int y0 = std::min(int(y), h - 2 < 0 ? 0 : h - 2);
      const double ax = x - x0, ay = y - y0;
      const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
      const auto& b00 = backward_px.at<cv::Vec2f>(y0, x0);
      const auto& b01 = backward_px.at<cv::Vec2f>(y0, x1);
      const auto& b10 = backward_px.at<cv::Vec2f>(y1, x0);
      const auto& b11 = backward_px.at<cv::Vec2f>(y1, x1);
      double b[2];
      for (int k = 0; k < 2; ++k) {
        b[k] = (1 - ay) * ((1 - ax) * b00[k] + ax * b01[k]) + ay * ((1 - ax) * b10[k] + ax * b11[k]);
      }
      const double eu = f[c][0] + b[0], ev = f[c][1] + b[1];
      if (eu * eu + ev * ev <= max_sq) m[c] = 255;
    }
  }
  return mask;
}

}  // namespace wallflow::vision
