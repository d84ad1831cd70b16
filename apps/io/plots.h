#pragma once
/// \file
/// Pictures of runs: the top-view map of a 2D flight and the q(theta) curve.
/// Drawn with OpenCV; returned as 8-bit BGR images.

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "render/mesh.h"

namespace wallflow::loop {

/// Wall directions at one point of the path (world frame, radians, lines: mod pi).
struct WallTick {
  Eigen::Vector2d p_W{0, 0};
  bool has_true = false, has_estimate = false;
  double true_rad = 0.0;       ///< The nearest wall's direction, from the scene.
  double estimate_rad = 0.0;   ///< The wall direction the controller believes.
  bool held = false;           ///< The estimate is the dead-reckoned belief (no data).
};

/// A flight path for the map, in the world frame (metres).
struct MapPath {
  std::vector<WallTick> ticks;           ///< Drawn as short lines centred on the path.
  std::vector<Eigen::Vector2d> p_W;      ///< Path points (possibly decimated), in time order.
  std::vector<double> t_s;               ///< Their times.
  std::vector<double> clearance_m;       ///< Clearance at each point (for clearance.png).
  std::vector<Eigen::Vector2d> collisions_W;
  Eigen::Vector2d start_W{0, 0}, end_W{0, 0};
  double start_yaw_rad = 0.0, end_yaw_rad = 0.0;
};

/// Top view: wall segments (textureless ones in orange, others in dark grey),
/// the path coloured by time (viridis: dark blue early, yellow late), collisions
/// as red crosses, start (green) and end (black) with heading ticks, a scale
/// bar, a colour key and a title. `textureless[s]` flags segment s. Wall ticks:
/// the true direction in blue, the believed one in magenta (dashed grey when held),
/// with a legend.
cv::Mat DrawMap(const std::vector<render::Segment2>& walls, const std::vector<bool>& textureless,
                const MapPath& path, const std::string& title);

/// An equilibrium to mark on the q curve.
struct CurveMark {
  double theta_rad;
  bool stable;
};

/// q(theta) over [0, 2 pi): axes in multiples of pi/2, the zero line,
/// equilibria (filled = stable, hollow = unstable), theta_r as a dashed line,
/// and optional extra curves (same theta samples) with labels.
cv::Mat DrawQCurve(const std::vector<double>& theta_rad,
                   const std::vector<std::vector<double>>& q_curves,
                   const std::vector<std::string>& labels, const std::vector<CurveMark>& marks,
                   double theta_r_rad, const std::string& title);

/// A time series plot: x = t_s, one curve per series (same length as t_s),
/// optional horizontal reference lines (e.g. the radius, the desired distance).
cv::Mat DrawTimeSeries(const std::vector<double>& t_s,
                       const std::vector<std::vector<double>>& series,
                       const std::vector<std::string>& labels,
                       const std::vector<std::pair<double, std::string>>& reference_lines,
                       const std::string& y_label, const std::string& title);

/// The same with any x axis (x values ascending) and its label; each curve's
/// points are also marked with dots (sweeps have few x values).
cv::Mat DrawLinePlot(const std::vector<double>& x, const std::vector<std::vector<double>>& series,
                     const std::vector<std::string>& labels,
                     const std::vector<std::pair<double, std::string>>& reference_lines,
                     const std::string& x_label, const std::string& y_label,
                     const std::string& title);

/// PNG bytes of an image (for WriteFileAtomic). Throws std::runtime_error on failure.
std::string EncodePng(const cv::Mat& image);

}  // namespace wallflow::loop
