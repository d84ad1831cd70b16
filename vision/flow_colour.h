#pragma once
/// \file
/// Colour-coded pictures of dense pixel flow (the Middlebury colour wheel).

#include <opencv2/core.hpp>

namespace wallflow::vision {

/// CV_8UC3 (BGR) picture of flow_px (CV_32FC2): hue is the direction on the
/// Middlebury colour wheel (Baker et al. 2011, their colorcode.cpp: 55 hues,
/// red = +u, i.e. rightwards; yellow-green = +v, downwards), saturation the
/// magnitude relative to max_magnitude_px (<= 0: the largest valid magnitude).
/// Pixels where valid (CV_8UC1, optional) is 0, or the flow is not finite, are black.
cv::Mat FlowToColour(const cv::Mat& flow_px, const cv::Mat& valid = cv::Mat(),
                     double max_magnitude_px = 0.0);

}  // namespace wallflow::vision
