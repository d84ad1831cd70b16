#include "apps/io/sim_video.h"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

namespace wallflow::loop {
namespace {

constexpr int kWidth = 720;           // Frame width (px); even, as encoders want.
constexpr int kStripHeight = 96;      // Panorama and flow strips.
constexpr int kPlotHeight = 200;      // Circle-flow plot.
constexpr int kMapHeight = 400;       // Top view.
constexpr int kTitleHeight = 24;
const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrey(110, 110, 110),
    kLightGrey(225, 225, 225), kOrange(0, 140, 255), kRed(0, 0, 230), kBlue(200, 90, 0);

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45,
          const cv::Scalar& colour = kBlack) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

void PutStrip(cv::Mat& frame, int y0, const cv::Mat& image, const std::string& label) {
  cv::Mat roi = frame(cv::Rect(0, y0, kWidth, kStripHeight));
  if (image.empty()) {
    roi.setTo(kLightGrey);
    Text(roi, label + ": none (ideal sensor)", {10, kStripHeight / 2});
    return;
  }
  cv::Mat resized;
  cv::resize(image, resized, roi.size(), 0, 0, cv::INTER_NEAREST);
  if (resized.channels() == 1) cv::cvtColor(resized, resized, cv::COLOR_GRAY2BGR);
  resized.copyTo(roi);
  Text(roi, label, {6, 16}, 0.45, kWhite);
}

}  // namespace

struct SimVideo::Impl {
  cv::VideoWriter writer;
  cv::Mat frame;
  cv::Mat map_base;  ///< Walls and grid, drawn once.
  Eigen::Vector2d lo{0, 0};
  double scale = 1.0;  ///< px per m.
  int map_w = kWidth;
  std::filesystem::path file;

  cv::Point Px(const Eigen::Vector2d& p) const {
    return cv::Point(static_cast<int>(std::lround((p.x() - lo.x()) * scale * 16)) +
                         (kWidth - map_w) / 2 * 16,
                     static_cast<int>(std::lround((kMapHeight - (p.y() - lo.y()) * scale) * 16)));
  }
};

SimVideo::SimVideo(const std::filesystem::path& file, const std::vector<render::Segment2>& walls,
                   const std::vector<bool>& textureless, double fps)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file = file;
  const int height = kTitleHeight + 2 * kStripHeight + kPlotHeight + kMapHeight;
  m.writer.open(file.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps,
                cv::Size(kWidth, height), true);
  if (!m.writer.isOpened()) {
    throw std::runtime_error(fmt::format("{}: cannot open an mp4v video writer", file.string()));
  }
  m.frame = cv::Mat(height, kWidth, CV_8UC3, kWhite);

  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const auto& s : walls) {
    for (const auto& p : {s.a_W, s.b_W}) {
      if (!p.allFinite()) continue;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  if (!(hi.x() >= lo.x())) {
    lo = Eigen::Vector2d(-5, -5);
    hi = Eigen::Vector2d(5, 5);
  }
  const Eigen::Vector2d margin = 0.05 * (hi - lo).cwiseMax(Eigen::Vector2d(1, 1));
  lo -= margin;
  hi += margin;
  m.scale = std::min((kWidth - 10) / (hi.x() - lo.x()), (kMapHeight - 10) / (hi.y() - lo.y()));
  m.lo = lo - Eigen::Vector2d(0, (kMapHeight / m.scale - (hi.y() - lo.y())) / 2);
  m.map_w = static_cast<int>((hi.x() - lo.x()) * m.scale);
  m.map_base = cv::Mat(kMapHeight, kWidth, CV_8UC3, kWhite);
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const bool tl = i < textureless.size() && textureless[i];
    cv::line(m.map_base, m.Px(walls[i].a_W), m.Px(walls[i].b_W), tl ? kOrange : kGrey, tl ? 3 : 2,
             cv::LINE_AA, 4);
  }
}

SimVideo::~SimVideo() = default;

void SimVideo::Add(const cv::Mat& panorama_bgr, const cv::Mat& flow_colour_bgr,
                   const control::CircleFlow& measured, const control::CircleFlow& ideal,
                   const Eigen::Vector2d& p_W, double yaw_rad,
                   const std::vector<Eigen::Vector2d>& path, const std::string& title) {
  Impl& m = *impl_;
  cv::Mat& f = m.frame;
  f.setTo(kWhite);
  Text(f, title, {6, 17}, 0.5);
  int y = kTitleHeight;
  PutStrip(f, y, panorama_bgr, "camera");
  y += kStripHeight;
  PutStrip(f, y, flow_colour_bgr, "estimated flow");
  y += kStripHeight;

  // Circle flow: x = bearing alpha in [0, 2 pi), y = rad/s, symmetric range.
  cv::Mat plot = f(cv::Rect(0, y, kWidth, kPlotHeight));
  double top = 1e-3;
  for (std::size_t i = 0; i < ideal.size(); ++i) top = std::max(top, std::abs(ideal.flow_rad_per_s[i]));
  for (std::size_t i = 0; i < measured.size(); ++i) {
    if (measured.valid[i]) top = std::max(top, std::abs(measured.flow_rad_per_s[i]));
  }
  top *= 1.1;
  const int left = 40, right = kWidth - 10, ptop = 20, pbottom = kPlotHeight - 20;
  auto X = [&](double alpha) { return left + static_cast<int>((right - left) * alpha / (2 * M_PI)); };
  auto Y = [&](double v) {
    return (ptop + pbottom) / 2 - static_cast<int>((pbottom - ptop) / 2 * v / top);
  };
  cv::line(plot, {left, Y(0)}, {right, Y(0)}, kLightGrey);
  for (int k = 0; k <= 4; ++k) cv::line(plot, {X(k * M_PI / 2), ptop}, {X(k * M_PI / 2), pbottom}, kLightGrey);
  Text(plot, fmt::format("circle flow, +-{:.2f} rad/s: ideal (blue) vs measured (red; x = missing)", top),
       {left, 14}, 0.4);
  for (std::size_t i = 0; i + 1 < ideal.size(); ++i) {
    cv::line(plot, {X(ideal.grid.alpha_rad(i)), Y(ideal.flow_rad_per_s[i])},
             {X(ideal.grid.alpha_rad(i + 1)), Y(ideal.flow_rad_per_s[i + 1])}, kBlue, 1, cv::LINE_AA);
  }
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const int px = X(measured.grid.alpha_rad(i));
    if (measured.valid[i]) {
      cv::circle(plot, {px, Y(measured.flow_rad_per_s[i])}, 2, kRed, cv::FILLED, cv::LINE_AA);
    } else {
      cv::drawMarker(plot, {px, Y(0)}, kGrey, cv::MARKER_TILTED_CROSS, 5);
    }
  }
  y += kPlotHeight;

  cv::Mat map = f(cv::Rect(0, y, kWidth, kMapHeight));
  m.map_base.copyTo(map);
  for (std::size_t i = 1; i < path.size(); ++i) {
    cv::line(map, m.Px(path[i - 1]), m.Px(path[i]), kBlue, 1, cv::LINE_AA, 4);
  }
  const Eigen::Vector2d nose = p_W + 0.5 * Eigen::Vector2d(std::cos(yaw_rad), std::sin(yaw_rad));
  cv::circle(map, m.Px(p_W), static_cast<int>(4 * 16), kRed, 2, cv::LINE_AA, 4);
  cv::line(map, m.Px(p_W), m.Px(nose), kRed, 2, cv::LINE_AA, 4);

  m.writer.write(f);
  ++frames_;
}

void SimVideo::Close() { impl_->writer.release(); }

}  // namespace wallflow::loop
