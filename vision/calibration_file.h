#pragma once
/// \file
/// The OpenCV fisheye calibration file behind `--camera kb:FILE`: the YAML that
/// cv::FileStorage writes (`%YAML:1.0`, matrices as `!!opencv-matrix` maps of
/// rows, cols, dt and data), read here with yaml-cpp. OpenCV's own parser is not
/// used on users' files: fuzzing found it allocating a declared 1e9-row matrix,
/// throwing std::length_error and looping forever on a 101-byte file.

#include <array>
#include <optional>
#include <string>

namespace wallflow::vision {

struct KbCalibration {
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< camera_matrix (0,0) (1,1) (0,2) (1,2), pixels
  std::array<double, 4> k{};              ///< distortion_coefficients k1..k4
  int width = 0, height = 0;              ///< image_width / image_height (or width / height)
  /// frame_readout_s (optional, [0, 1) s): the rolling shutter's readout time
  /// of a frame, top row to bottom row.
  std::optional<double> readout_s;
};

/// Reads `path`. Keys: camera_matrix (a 3x3 !!opencv-matrix, or a flat list of
/// 9 numbers), distortion_coefficients (4 values, any shape), image_width and
/// image_height (integers; `width` and `height` are accepted too), and
/// optionally frame_readout_s (a number of seconds). Throws
/// std::invalid_argument "path:line: what" for a file that is missing, larger
/// than 1 MiB, not YAML, or lacks a key or has one of the wrong shape or type.
/// Values are checked for shape and type only; CameraModel checks their range.
KbCalibration ReadKbCalibration(const std::string& path);

}  // namespace wallflow::vision
