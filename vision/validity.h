#pragma once
/// \file
/// Where optic flow is measured: a texture test on the image and a
/// forward-backward consistency test on the flow. Pixels that fail become
/// invalid (the paper's "no flow measured", Section 3), never zero flow.

#include <opencv2/core.hpp>

namespace wallflow::vision {

/// Parameters of the validity tests.
struct ValidityParams {
  /// Side of the structure-tensor window, pixels (odd, >= 3).
  int structure_window_px = 5;
  /// Threshold on the smaller eigenvalue of the structure tensor, as
  /// cv::cornerMinEigenVal computes it for an 8-bit image with a 3x3 Sobel:
  /// grey scaled to [0, 1], window mean of gradient products, gradient about
  /// twice the per-pixel difference. 1e-4 sits above 8-bit sensor noise
  /// (sigma 2 grey levels gives about 4e-5) and well below the procedural wall
  /// textures (1e-3 and more).
  double min_eigenvalue = 1e-4;
  /// Largest |forward(p) + backward(p + forward(p))|, pixels, for a consistent
  /// pixel. <= 0 disables the test (it needs a second, backward flow).
  double max_forward_backward_px = 0.0;
};

/// CV_8UC1, 255 where grey (CV_8UC1) has enough texture: the smaller eigenvalue
/// of its structure tensor over a window of `structure_window_px` is at least
/// `min_eigenvalue`. Throws std::invalid_argument on a non-grey image or bad params.
cv::Mat TextureMask(const cv::Mat& grey, const ValidityParams& params);

/// CV_8UC1, 255 where the forward flow (frame 0 -> 1) and the backward flow
/// (1 -> 0), both CV_32FC2 pixels/frame of the same size, agree: the backward
/// flow sampled bilinearly at p + forward(p) cancels forward(p) to within
/// max_px. Pixels whose end point leaves the image are inconsistent (0).
cv::Mat ForwardBackwardMask(const cv::Mat& forward_px, const cv::Mat& backward_px, double max_px);

}  // namespace wallflow::vision
