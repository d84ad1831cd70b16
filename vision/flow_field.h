#pragma once
/// \file
/// Dense image-plane optic flow: pixels per frame, with a validity mask.
///
/// Image-plane flow lives here; angular flow on the circle and the sphere (rad/s)
/// has its own types, control::CircleFlow and control::SphereFlow. The two never
/// mix: vision/resampling.h converts one into the other through a CameraModel.

#include <opencv2/core.hpp>

namespace wallflow::vision {

/// Forward flow from frame 0 to frame 1 on frame 0's pixel grid.
///
/// flow_px_per_frame is CV_32FC2: at the centre (col + 0.5, row + 0.5) of pixel
/// (col, row) of frame 0, (du, dv) in pixels, so that the surface point seen
/// there in frame 0 is seen at (col + 0.5 + du, row + 0.5 + dv) in frame 1
/// (u to the right, v down). valid is CV_8UC1 of the same size: non-zero where
/// flow was measured, 0 where it was not (textureless, outside a fisheye's
/// image circle, inconsistent forward and backward). An invalid pixel is "no
/// flow measured", never "zero flow"; its flow value is meaningless.
struct PixelFlow {
  cv::Mat flow_px_per_frame;
  cv::Mat valid;

  int width() const { return flow_px_per_frame.cols; }
  int height() const { return flow_px_per_frame.rows; }
  cv::Size size() const { return flow_px_per_frame.size(); }
};

}  // namespace wallflow::vision
