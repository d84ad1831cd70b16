#pragma once
/// \file
/// Endpoint error of a dense pixel flow against ground truth.

#include <cstddef>

#include <opencv2/core.hpp>

namespace wallflow::vision {

/// Middlebury codes unknown ground-truth flow as components > 1e9.
inline constexpr float kUnknownFlowThreshold = 1e9f;

/// Endpoint error statistics, pixels, over the pixels that count.
struct EndpointError {
  double mean_px = 0.0;   ///< Mean |f - f_true|.
  double rms_px = 0.0;    ///< sqrt(mean |f - f_true|^2): what OpenCV's accuracy tests bound.
  double max_px = 0.0;
  std::size_t count = 0;  ///< Pixels compared.
};

/// Compares flow with truth (both CV_32FC2, same size) over the pixels where the
/// truth is known (finite, components <= 1e9), the estimate is finite and, if
/// mask is non-empty (CV_8UC1, same size), mask is non-zero.
/// Throws std::invalid_argument on mismatched sizes or types.
EndpointError ComputeEndpointError(const cv::Mat& flow_px, const cv::Mat& truth_px,
                                   const cv::Mat& mask = cv::Mat());

}  // namespace wallflow::vision
