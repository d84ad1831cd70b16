#pragma once
/// \file
/// overlay.mp4 of `wallflow video`: each frame with its flow arrows (measured in
/// yellow, after derotation with the gyro in green), the circle of bearings
/// drawn where it crosses the image (a bar per measured bearing, length
/// proportional to its translational flow), the command, and a strip with the
/// circle flow over the bearings in view.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "control/circle_flow.h"
#include "control/wall_law_2d.h"
#include "vision/camera_model.h"

namespace wallflow::loop {

/// Arrow positions: a grid every 40 px inside the camera mask (non-zero).
std::vector<cv::Point> OverlayArrowGrid(const vision::CameraModel& camera, const cv::Mat& mask);

/// Draws one overlay frame (the image with everything on it, and the strip
/// below). Pure; used by VideoOverlay and for docs pictures.
cv::Mat DrawOverlayFrame(const cv::Mat& bgr, const vision::CameraRig& rig,
                         const std::vector<cv::Point>& arrows, const std::vector<cv::Vec2f>& arrow_flow,
                         const std::vector<std::uint8_t>& arrow_valid, const Eigen::Vector3d& gyro_w_C,
                         double dt_s, const control::CircleFlow& circle, const control::Command2D& command,
                         double t_s, double residual_rad_per_s);

/// Writes overlay frames (mp4v) to a file.
class VideoOverlay {
 public:
  /// Throws std::runtime_error naming the file if the writer cannot be opened.
  VideoOverlay(const std::string& path, const vision::CameraRig& rig, double fps, int width, int height);
  ~VideoOverlay();
  void Add(const cv::Mat& bgr, const std::vector<cv::Point>& arrows, const std::vector<cv::Vec2f>& arrow_flow,
           const std::vector<std::uint8_t>& arrow_valid, const Eigen::Vector3d& gyro_w_C, double dt_s,
           const control::CircleFlow& circle, const control::Command2D& command, double t_s,
           double residual_rad_per_s);
  void Close();
  /// The last frame drawn (empty before the first).
  const cv::Mat& last() const { return last_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  cv::Mat last_;
};

}  // namespace wallflow::loop
