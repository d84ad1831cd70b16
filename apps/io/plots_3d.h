#pragma once
/// \file
/// Pictures of 3D runs: a side view (altitude over distance travelled) and the
/// top view of apps/io/plots.h placed side by side.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace wallflow::loop {

/// Side view: x = distance travelled along the path (m), y = height z (m): the
/// vehicle's z (blue) and the surface straight below it, z - altitude (brown, filled
/// down to the frame; gaps where nothing is below), collisions as red crosses.
/// All vectors the same length; non-finite ground values are skipped.
cv::Mat DrawSideView(const std::vector<double>& distance_m, const std::vector<double>& z_m,
                     const std::vector<double>& ground_z_m,
                     const std::vector<double>& collision_distance_m,
                     const std::vector<double>& collision_z_m, const std::string& title);

/// `left` and `right` side by side on white, top-aligned (the shorter padded).
cv::Mat SideBySide(const cv::Mat& left, const cv::Mat& right);

}  // namespace wallflow::loop
