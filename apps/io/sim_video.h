#pragma once
/// \file
/// video.mp4 of a 2D run: per frame the rendered panorama, the colour-coded
/// estimated flow, the circle flow (measured vs. the ideal sensor's exact flow
/// at the same pose) and the top view with the path so far.

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "control/circle_flow.h"
#include "render/mesh.h"

namespace wallflow::loop {

/// Writes frames of a fixed layout to an .mp4 file: OpenCV's FFmpeg backend
/// with the mp4v (MPEG-4 part 2) fourcc, which Debian's OpenCV 4.6 writes.
class SimVideo {
 public:
  /// walls: the top-view outline (render::SliceAtHeight); fps > 0. Throws
  /// std::runtime_error naming the file if the writer cannot be opened.
  SimVideo(const std::filesystem::path& file, const std::vector<render::Segment2>& walls,
           const std::vector<bool>& textureless, double fps);
  ~SimVideo();

  /// One frame. panorama_bgr / flow_colour_bgr may be empty (ideal sensor);
  /// ideal is the exact flow at the same pose; p_W/yaw the pose; path the
  /// positions so far; title a line of text.
  void Add(const cv::Mat& panorama_bgr, const cv::Mat& flow_colour_bgr,
           const control::CircleFlow& measured, const control::CircleFlow& ideal,
           const Eigen::Vector2d& p_W, double yaw_rad, const std::vector<Eigen::Vector2d>& path,
           const std::string& title);

  /// Flushes and closes the file.
  void Close();
  std::int64_t frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::int64_t frames_ = 0;
};

}  // namespace wallflow::loop
