#include "apps/io/video_overlay.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "apps/sim/closed_loop.h"
#include "apps/io/video_reader.h"
#include "vision/derotation.h"

namespace wallflow::loop {
namespace {

constexpr int kArrowStep_px = 40;
constexpr int kStripHeight_px = 140;
constexpr double kArrowScale = 4.0;         // Arrow length per pixel of flow.
constexpr double kBarScale_px_per_rad_s = 120.0;  // Circle bars on the image.
const cv::Scalar kYellow(0, 220, 255), kGreen(60, 220, 60), kRed(40, 40, 230), kBlue(220, 120, 30),
    kWhite(255, 255, 255), kBlack(0, 0, 0), kGrey(150, 150, 150);

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale, const cv::Scalar& colour) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, kBlack, 3, cv::LINE_AA);
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

/// Wraps an angle into (-pi, pi].
double Wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

}  // namespace

std::vector<cv::Point> OverlayArrowGrid(const vision::CameraModel& camera, const cv::Mat& mask) {
  std::vector<cv::Point> out;
  for (int r = kArrowStep_px / 2; r < camera.height(); r += kArrowStep_px) {
    for (int c = kArrowStep_px / 2; c < camera.width(); c += kArrowStep_px) {
      if (mask.empty() || mask.at<std::uint8_t>(r, c)) out.emplace_back(c, r);
    }
  }
  return out;
}

cv::Mat DrawOverlayFrame(const cv::Mat& bgr, const vision::CameraRig& rig,
                         const std::vector<cv::Point>& arrows, const std::vector<cv::Vec2f>& arrow_flow,
                         const std::vector<std::uint8_t>& arrow_valid, const Eigen::Vector3d& gyro_w_C,
                         double dt_s, const control::CircleFlow& circle, const control::Command2D& command,
                         double t_s, double residual_rad_per_s) {
  const int W = bgr.cols, H = bgr.rows;
  cv::Mat f(H + kStripHeight_px, W, CV_8UC3, kWhite);
  cv::Mat top = f(cv::Rect(0, 0, W, H));
  if (bgr.channels() == 1) {
    cv::cvtColor(bgr, top, cv::COLOR_GRAY2BGR);
  } else {
    bgr.copyTo(top);
  }
  const vision::CameraModel& cam = rig.model;
  const Eigen::Matrix3d R_C1C0 = vision::RotationC1C0(rig.R_BC, rig.R_BC * gyro_w_C, dt_s);
  // Flow arrows: measured (yellow) and derotated (green), both scaled.
  for (std::size_t i = 0; i < arrows.size() && i < arrow_flow.size(); ++i) {
    if (!arrow_valid[i]) continue;
    const cv::Point2d p(arrows[i].x + 0.5, arrows[i].y + 0.5);
    const cv::Vec2f m = arrow_flow[i];
    cv::arrowedLine(top, p, p + kArrowScale * cv::Point2d(m[0], m[1]), kYellow, 1, cv::LINE_AA, 0, 0.25);
    const auto ray = cam.PixelToRay({p.x, p.y});
    if (!ray) continue;
    const auto rot = cam.RayToPixel(R_C1C0 * *ray);
    if (!rot) continue;
    const cv::Point2d t(m[0] - (rot->x() - p.x), m[1] - (rot->y() - p.y));
    cv::arrowedLine(top, p, p + kArrowScale * t, kGreen, 2, cv::LINE_AA, 0, 0.25);
  }
  // The circle of bearings where it crosses the image: a bar per bearing.
  const Eigen::Matrix3d R_CB = rig.R_BC.transpose();
  double lo_alpha = M_PI, hi_alpha = -M_PI;
  for (std::size_t i = 0; i < circle.size(); ++i) {
    const double a = circle.grid.alpha_rad(i);
    const auto uv = cam.RayToPixel(R_CB * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0));
    if (!uv) continue;
    lo_alpha = std::min(lo_alpha, Wrap(a));
    hi_alpha = std::max(hi_alpha, Wrap(a));
    const cv::Point base(static_cast<int>(uv->x()), static_cast<int>(uv->y()));
    if (circle.valid[i]) {
      const int len = static_cast<int>(std::lround(-kBarScale_px_per_rad_s * circle.flow_rad_per_s[i]));
      cv::line(top, base, base + cv::Point(0, len), kRed, 3, cv::LINE_AA);
      cv::circle(top, base, 2, kWhite, cv::FILLED);
    } else {
      cv::drawMarker(top, base, kGrey, cv::MARKER_TILTED_CROSS, 7, 1);
    }
  }
  // The command: an arrow at the top centre, left for q > 0 (anticlockwise).
  const cv::Point c0(W / 2, 30);
  const int qlen = static_cast<int>(std::lround(std::clamp(-200.0 * command.q, -W / 2.0 + 10, W / 2.0 - 10)));
  cv::arrowedLine(top, c0, c0 + cv::Point(qlen, 0), kBlue, 4, cv::LINE_AA, 0, 0.2);
  Text(top,
       fmt::format("t {:.2f} s  q {:+.3f} rad/s  mu {:.3f} /s  theta_r {:.2f}  side {}  valid {:.0f} %", t_s,
                   command.q, command.mu_per_s, command.theta_ref_rad, WallSideName(command.side),
                   100 * circle.valid_fraction()),
       {8, H - 30}, 0.45, kWhite);
  Text(top,
       fmt::format("gyro (C) {:+.3f} {:+.3f} {:+.3f} rad/s  residual rotation {:.3f} rad/s", gyro_w_C.x(),
                   gyro_w_C.y(), gyro_w_C.z(), residual_rad_per_s),
       {8, H - 10}, 0.45, kWhite);
  Text(top, "yellow: measured flow  green: derotated (x4)  red: circle flow  blue: q", {8, 16}, 0.4, kWhite);

  // Strip: circle flow over the bearings in view, alpha from hi (left) to lo (right).
  cv::Mat strip = f(cv::Rect(0, H, W, kStripHeight_px));
  if (hi_alpha > lo_alpha) {
    double top_v = 0.05;
    for (std::size_t i = 0; i < circle.size(); ++i) {
      if (circle.valid[i]) top_v = std::max(top_v, std::abs(circle.flow_rad_per_s[i]));
    }
    top_v *= 1.1;
    const int left = 50, right = W - 10, y0 = 15, y1 = kStripHeight_px - 20;
    auto X = [&](double a) {
      return left + static_cast<int>((right - left) * (hi_alpha - a) / (hi_alpha - lo_alpha));
    };
    auto Y = [&](double v) { return (y0 + y1) / 2 - static_cast<int>((y1 - y0) / 2 * v / top_v); };
    cv::line(strip, {left, Y(0)}, {right, Y(0)}, kGrey);
    cv::rectangle(strip, {left, y0}, {right, y1}, kGrey);
    cv::putText(strip, fmt::format("circle flow (rad/s, +-{:.2f}) over bearings {:.0f} .. {:.0f} deg", top_v,
                                   hi_alpha * 180 / M_PI, lo_alpha * 180 / M_PI),
                {left, 12}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kBlack, 1, cv::LINE_AA);
    for (std::size_t i = 0; i < circle.size(); ++i) {
      const double a = Wrap(circle.grid.alpha_rad(i));
      if (a < lo_alpha || a > hi_alpha) continue;
      if (circle.valid[i]) {
        cv::circle(strip, {X(a), Y(circle.flow_rad_per_s[i])}, 3, kRed, cv::FILLED, cv::LINE_AA);
      } else {
        cv::drawMarker(strip, {X(a), Y(0)}, kGrey, cv::MARKER_TILTED_CROSS, 6);
      }
    }
  }
  return f;
}

struct VideoOverlay::Impl {
  VideoWriterFile writer;
  vision::CameraRig rig;
  Impl(const std::string& path, const vision::CameraRig& r, double fps, int w, int h)
      : writer(path, "mp4v", fps, cv::Size(w, h + kStripHeight_px), true), rig(r) {}
};

VideoOverlay::VideoOverlay(const std::string& path, const vision::CameraRig& rig, double fps, int width,
                           int height)
    : impl_(std::make_unique<Impl>(path, rig, fps, width, height)) {}

VideoOverlay::~VideoOverlay() = default;

void VideoOverlay::Add(const cv::Mat& bgr, const std::vector<cv::Point>& arrows,
                       const std::vector<cv::Vec2f>& arrow_flow, const std::vector<std::uint8_t>& arrow_valid,
                       const Eigen::Vector3d& gyro_w_C, double dt_s, const control::CircleFlow& circle,
                       const control::Command2D& command, double t_s, double residual_rad_per_s) {
  last_ = DrawOverlayFrame(bgr, impl_->rig, arrows, arrow_flow, arrow_valid, gyro_w_C, dt_s, circle, command,
                           t_s, residual_rad_per_s);
  impl_->writer.Write(last_);
}

void VideoOverlay::Close() { impl_->writer.Close(); }

}  // namespace wallflow::loop
