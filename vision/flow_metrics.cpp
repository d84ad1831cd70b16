#include "vision/flow_metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace wallflow::vision {

EndpointError ComputeEndpointError(const cv::Mat& flow_px, const cv::Mat& truth_px,
                                   const cv::Mat& mask) {
  if (flow_px.type() != CV_32FC2 || truth_px.type() != CV_32FC2) {
    throw std::invalid_argument("endpoint error: flows must be CV_32FC2");
  }
  if (flow_px.size() != truth_px.size() || (!mask.empty() && mask.size() != flow_px.size())) {
    throw std::invalid_argument("endpoint error: sizes differ (" + std::to_string(flow_px.cols) +
                                "x" + std::to_string(flow_px.rows) + " vs " +
                                std::to_string(truth_px.cols) + "x" +
                                std::to_string(truth_px.rows) + ")");
  }
  if (!mask.empty() && mask.type() != CV_8UC1) {
    throw std::invalid_argument("endpoint error: mask must be CV_8UC1");
  }
  EndpointError e;
  double sum = 0.0, sum_sq = 0.0;
  for (int r = 0; r < flow_px.rows; ++r) {
    const auto* f = flow_px.ptr<cv::Vec2f>(r);
    const auto* t = truth_px.ptr<cv::Vec2f>(r);
    const std::uint8_t* m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < flow_px.cols; ++c) {
      if (m && !m[c]) continue;
      const bool known = std::isfinite(t[c][0]) && std::isfinite(t[c][1]) &&
                         std::abs(t[c][0]) <= kUnknownFlowThreshold &&
                         std::abs(t[c][1]) <= kUnknownFlowThreshold;
      if (!known || !std::isfinite(f[c][0]) || !std::isfinite(f[c][1])) continue;
      const double du = double(f[c][0]) - t[c][0], dv = double(f[c][1]) - t[c][1];
      const double sq = du * du + dv * dv;
      sum += std::sqrt(sq);
      sum_sq += sq;
      e.max_px = std::max(e.max_px, std::sqrt(sq));
      ++e.count;
    }
  }
  if (e.count > 0) {
    e.mean_px = sum / double(e.count);
    e.rms_px = std::sqrt(sum_sq / double(e.count));
  }
  return e;
}

}  // namespace wallflow::vision
