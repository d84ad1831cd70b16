#include "vision/validity.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace wallflow::vision {

cv::Mat TextureMask(const cv::Mat& grey, const ValidityParams& params) {
  if (grey.empty() || grey.type() != CV_8UC1) {
    throw std::invalid_argument("texture mask: image must be 8-bit grey (CV_8UC1)");
  }
  if (params.structure_window_px < 3 || params.structure_window_px % 2 == 0) {
    throw std::invalid_argument("texture mask: structure window must be odd and >= 3, got " +
                                std::to_string(params.structure_window_px));
  }
  if (!(params.min_eigenvalue >= 0.0)) {
    throw std::invalid_argument("texture mask: min eigenvalue must be >= 0, got " +
                                std::to_string(params.min_eigenvalue));
  }
  cv::Mat eig;
  cv::cornerMinEigenVal(grey, eig, params.structure_window_px, 3, cv::BORDER_REFLECT101);
  cv::Mat mask;
  cv::compare(eig, params.min_eigenvalue, mask, cv::CMP_GE);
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
