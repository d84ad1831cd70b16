#include "apps/io/plots.h"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "control/frames.h"

namespace wallflow::loop {
namespace {

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrey(110, 110, 110),
    kLightGrey(225, 225, 225), kOrange(0, 140, 255), kRed(0, 0, 230), kGreen(0, 160, 0),
    kBlue(200, 90, 0);

cv::Vec3b Viridis(double f) {
  static const cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int i = 0; i < 256; ++i) ramp.at<std::uint8_t>(0, i) = static_cast<std::uint8_t>(i);
    cv::Mat colour;
    cv::applyColorMap(ramp, colour, cv::COLORMAP_VIRIDIS);
    return colour;
  }();
  const int i = std::clamp(static_cast<int>(f * 255.0), 0, 255);
  return lut.at<cv::Vec3b>(0, i);
}

double NiceLength(double target) {
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * p >= target * 0.7) return m * p;
  }
  return 10.0 * p;
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5,
          const cv::Scalar& colour = kBlack, int thickness = 1) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thickness, cv::LINE_AA);
}

}  // namespace

namespace {

const cv::Scalar kMagenta(200, 0, 200), kTickGrey(150, 150, 150);

/// The map's world-to-image transform: the box around the walls and the path,
/// 10 % larger, at most 900 px a side.
struct MapCanvas {
  static constexpr int kMaxSide = 900, kTop = 40, kBottom = 60, kSide = 20;
  static constexpr int kShift = 4;  // Sub-pixel drawing: coordinates * 16.
  Eigen::Vector2d lo, hi;
  double scale = 1.0;  // px per m

  cv::Point2d px(const Eigen::Vector2d& p) const {
    return cv::Point2d(kSide + (p.x() - lo.x()) * scale, kTop + (hi.y() - p.y()) * scale);
  }
  cv::Point fx(const Eigen::Vector2d& p) const {
    const cv::Point2d q = px(p);
    return cv::Point(static_cast<int>(std::lround(q.x * 16)), static_cast<int>(std::lround(q.y * 16)));
  }
};

MapCanvas FitMap(const std::vector<render::Segment2>& walls, const MapPath& path) {
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  auto grow = [&](const Eigen::Vector2d& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const auto& s : walls) {
    grow(s.a_W);
    grow(s.b_W);
  }
  for (const auto& p : path.p_W) grow(p);
  grow(path.start_W);
  grow(path.end_W);
  if (!(hi.x() >= lo.x())) {
    lo = Eigen::Vector2d(-1, -1);
    hi = Eigen::Vector2d(1, 1);
  }
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d(1.0, 1.0));
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  MapCanvas m;
  m.lo = mid - 0.55 * extent;
  m.hi = mid + 0.55 * extent;
  m.scale = MapCanvas::kMaxSide / std::max(m.hi.x() - m.lo.x(), m.hi.y() - m.lo.y());
  return m;
}

/// The path coloured by time, the wall ticks, collisions, start and end poses.
void DrawMapPath(cv::Mat& img, const MapCanvas& m, const MapPath& path, double t0, double t1) {
  constexpr int kShift = MapCanvas::kShift;
  for (std::size_t i = 1; i < path.p_W.size(); ++i) {
    const double f = t1 > t0 ? (path.t_s[i] - t0) / (t1 - t0) : 0.0;
    const cv::Vec3b c = Viridis(f);
    cv::line(img, m.fx(path.p_W[i - 1]), m.fx(path.p_W[i]), cv::Scalar(c[0], c[1], c[2]), 1,
             cv::LINE_AA, kShift);
  }
  const double tick_m = std::max(0.25, 0.02 * std::max(m.hi.x() - m.lo.x(), m.hi.y() - m.lo.y()));
  auto tick = [&](const Eigen::Vector2d& p, double dir, const cv::Scalar& colour, int width) {
    const Eigen::Vector2d u(std::cos(dir), std::sin(dir));
    cv::line(img, m.fx(p - 0.5 * tick_m * u), m.fx(p + 0.5 * tick_m * u), colour, width, cv::LINE_AA,
             kShift);
  };
  for (const auto& t : path.ticks) {
    if (t.has_true) tick(t.p_W, t.true_rad, kBlue, 3);
    if (t.has_estimate) tick(t.p_W, t.estimate_rad, t.held ? kTickGrey : kMagenta, t.held ? 1 : 2);
  }
  for (const auto& c : path.collisions_W) {
    const cv::Point2d q = m.px(c);
    cv::drawMarker(img, cv::Point(static_cast<int>(q.x), static_cast<int>(q.y)), kRed,
                   cv::MARKER_TILTED_CROSS, 12, 2, cv::LINE_AA);
  }
  auto pose_marker = [&](const Eigen::Vector2d& p, double yaw, const cv::Scalar& colour,
                         bool square) {
    const cv::Point2d q = m.px(p);
    const cv::Point c(static_cast<int>(q.x), static_cast<int>(q.y));
    if (square) {
      cv::rectangle(img, c - cv::Point(5, 5), c + cv::Point(5, 5), colour, cv::FILLED);
    } else {
      cv::circle(img, c, 6, colour, cv::FILLED, cv::LINE_AA);
    }
    const cv::Point tip(c.x + static_cast<int>(16 * std::cos(yaw)),
                        c.y - static_cast<int>(16 * std::sin(yaw)));
    cv::line(img, c, tip, colour, 2, cv::LINE_AA);
  };
  pose_marker(path.start_W, path.start_yaw_rad, kGreen, false);
  pose_marker(path.end_W, path.end_yaw_rad, kBlack, true);
}

/// The scale bar (bottom left), the time key (bottom right) and, with ticks, their legend.
void DrawMapKey(cv::Mat& img, const MapCanvas& m, bool ticks, double t0, double t1) {
  constexpr int kSide = MapCanvas::kSide;
  const double bar_m = NiceLength((m.hi.x() - m.lo.x()) / 5.0);
  const int y_bar = img.rows - 35;
  const int bar_px = static_cast<int>(bar_m * m.scale);
  cv::line(img, {kSide, y_bar}, {kSide + bar_px, y_bar}, kBlack, 3);
  cv::line(img, {kSide, y_bar - 6}, {kSide, y_bar + 6}, kBlack, 2);
  cv::line(img, {kSide + bar_px, y_bar - 6}, {kSide + bar_px, y_bar + 6}, kBlack, 2);
  Text(img, fmt::format("{:g} m", bar_m), {kSide, y_bar + 22}, 0.5);

  const int key_w = 160, key_x = img.cols - kSide - key_w;
  for (int i = 0; i < key_w; ++i) {
    const cv::Vec3b c = Viridis(static_cast<double>(i) / (key_w - 1));
    cv::line(img, {key_x + i, y_bar - 6}, {key_x + i, y_bar + 6}, cv::Scalar(c[0], c[1], c[2]));
  }
  Text(img, fmt::format("t {:g} s", t0), {key_x - 5, y_bar + 24}, 0.4);
  Text(img, fmt::format("{:g} s", t1), {key_x + key_w - 45, y_bar + 24}, 0.4);
  Text(img, "start", {key_x - 150, y_bar + 5}, 0.45, kGreen);
  Text(img, "end", {key_x - 95, y_bar + 5}, 0.45, kBlack);
  Text(img, "x collision", {key_x - 150, y_bar + 24}, 0.45, kRed);
  if (ticks) {
    const int lx = kSide + bar_px + 40, ly = y_bar - 4;
    cv::line(img, {lx, ly}, {lx + 22, ly}, kBlue, 3, cv::LINE_AA);
    Text(img, "nearest wall (true)", {lx + 28, ly + 5}, 0.42, kBlue);
    cv::line(img, {lx, ly + 18}, {lx + 22, ly + 18}, kMagenta, 2, cv::LINE_AA);
    Text(img, "wall from flow (believed)", {lx + 28, ly + 23}, 0.42, kMagenta);
    cv::line(img, {lx + 215, ly + 18}, {lx + 237, ly + 18}, kTickGrey, 1, cv::LINE_AA);
    Text(img, "held", {lx + 243, ly + 23}, 0.42, kTickGrey);
  }
}

}  // namespace

cv::Mat DrawMap(const std::vector<render::Segment2>& walls, const std::vector<bool>& textureless,
                const MapPath& path, const std::string& title) {
  const MapCanvas m = FitMap(walls, path);
  constexpr int kShift = MapCanvas::kShift;
  const int w = static_cast<int>((m.hi.x() - m.lo.x()) * m.scale) + 2 * MapCanvas::kSide;
  const int h = static_cast<int>((m.hi.y() - m.lo.y()) * m.scale) + MapCanvas::kTop + MapCanvas::kBottom;
  cv::Mat img(std::max(h, 200), std::max(w, 420), CV_8UC3, kWhite);

  // Grid every nice metre step.
  const double grid = NiceLength((m.hi.x() - m.lo.x()) / 8.0);
  for (double x = std::ceil(m.lo.x() / grid) * grid; x <= m.hi.x(); x += grid) {
    cv::line(img, m.fx({x, m.lo.y()}), m.fx({x, m.hi.y()}), kLightGrey, 1, cv::LINE_8, kShift);
  }
  for (double y = std::ceil(m.lo.y() / grid) * grid; y <= m.hi.y(); y += grid) {
    cv::line(img, m.fx({m.lo.x(), y}), m.fx({m.hi.x(), y}), kLightGrey, 1, cv::LINE_8, kShift);
  }
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const bool tl = i < textureless.size() && textureless[i];
    cv::line(img, m.fx(walls[i].a_W), m.fx(walls[i].b_W), tl ? kOrange : kGrey, tl ? 4 : 3,
             cv::LINE_AA, kShift);
  }
  const double t0 = path.t_s.empty() ? 0.0 : path.t_s.front();
  const double t1 = path.t_s.empty() ? 1.0 : path.t_s.back();
  DrawMapPath(img, m, path, t0, t1);
  Text(img, title, {MapCanvas::kSide, 26}, 0.6, kBlack, 1);
  DrawMapKey(img, m, !path.ticks.empty(), t0, t1);
  return img;
}

cv::Mat DrawQCurve(const std::vector<double>& theta_rad,
                   const std::vector<std::vector<double>>& q_curves,
                   const std::vector<std::string>& labels, const std::vector<CurveMark>& marks,
                   double theta_r_rad, const std::string& title) {
  constexpr int kW = 900, kH = 520, kL = 70, kR = 30, kT = 50, kB = 60;
  cv::Mat img(kH, kW, CV_8UC3, kWhite);
  double qmax = 1e-12;
  for (const auto& q : q_curves) {
    for (double v : q) {
      if (std::isfinite(v)) qmax = std::max(qmax, std::abs(v));
    }
  }
  qmax *= 1.1;
  auto px = [&](double th, double q) {
    return cv::Point(kL + static_cast<int>(std::lround(th / kTwoPi * (kW - kL - kR))),
                     kT + static_cast<int>(std::lround((qmax - q) / (2 * qmax) * (kH - kT - kB))));
  };
  // Axes and grid.
  const char* tick_names[] = {"0", "pi/2", "pi", "3pi/2", "2pi"};
  for (int k = 0; k <= 4; ++k) {
    const double th = k * kPi / 2;
    cv::line(img, px(th, qmax), px(th, -qmax), kLightGrey, 1);
    Text(img, tick_names[k], px(th, -qmax) + cv::Point(-12, 22), 0.5);
  }
  for (int k = -2; k <= 2; ++k) {
    const double q = k * qmax / 2.2;
    cv::line(img, px(0, q), px(kTwoPi, q), kLightGrey, 1);
    Text(img, fmt::format("{:.3g}", q), {5, px(0, q).y + 5}, 0.4);
  }
  cv::line(img, px(0, 0), px(kTwoPi, 0), kBlack, 1);  // Zero line.
  cv::rectangle(img, px(0, qmax), px(kTwoPi, -qmax), kBlack, 1);
  // theta_r, dashed.
  const double tr = WrapTwoPi(theta_r_rad);
  for (double q = -qmax; q < qmax; q += qmax / 20) {
    cv::line(img, px(tr, q), px(tr, std::min(q + qmax / 40, qmax)), kRed, 1);
  }
  Text(img, "theta_r", px(tr, qmax) + cv::Point(4, 16), 0.45, kRed);

  const cv::Scalar colours[] = {kBlue, kGreen, kOrange, cv::Scalar(150, 0, 150), kGrey};
  for (std::size_t c = 0; c < q_curves.size(); ++c) {
    const auto& q = q_curves[c];
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < theta_rad.size() && i < q.size(); ++i) {
      if (std::isfinite(q[i])) pts.push_back(px(theta_rad[i], q[i]));
    }
    cv::polylines(img, pts, false, colours[c % 5], 2, cv::LINE_AA);
    if (c < labels.size() && !labels[c].empty()) {
      const int y = kT + 18 + 18 * static_cast<int>(c);
      cv::line(img, {kW - kR - 260, y - 5}, {kW - kR - 235, y - 5}, colours[c % 5], 2);
      Text(img, labels[c], {kW - kR - 230, y}, 0.45);
    }
  }
  for (const auto& m : marks) {
    const cv::Point c = px(WrapTwoPi(m.theta_rad), 0);
    if (m.stable) {
      cv::circle(img, c, 6, kBlack, cv::FILLED, cv::LINE_AA);
    } else {
      cv::circle(img, c, 6, kWhite, cv::FILLED, cv::LINE_AA);
      cv::circle(img, c, 6, kBlack, 2, cv::LINE_AA);
    }
  }
  Text(img, title, {kL, 30}, 0.6);
  Text(img, "theta (rad)   filled: stable, hollow: unstable", {kL, kH - 12}, 0.45);
  return img;
}

cv::Mat DrawTimeSeries(const std::vector<double>& t_s,
                       const std::vector<std::vector<double>>& series,
                       const std::vector<std::string>& labels,
                       const std::vector<std::pair<double, std::string>>& reference_lines,
                       const std::string& y_label, const std::string& title) {
  return DrawLinePlot(t_s, series, labels, reference_lines, "t (s)", y_label, title);
}

cv::Mat DrawLinePlot(const std::vector<double>& t_s, const std::vector<std::vector<double>>& series,
                     const std::vector<std::string>& labels,
                     const std::vector<std::pair<double, std::string>>& reference_lines,
                     const std::string& x_label, const std::string& y_label,
                     const std::string& title) {
  constexpr int kW = 900, kH = 360, kL = 70, kR = 30, kT = 45, kB = 50;
  cv::Mat img(kH, kW, CV_8UC3, kWhite);
  const double t0 = t_s.empty() ? 0.0 : t_s.front();
  const double t1 = t_s.empty() || t_s.back() <= t0 ? t0 + 1.0 : t_s.back();
  double ymin = 0.0, ymax = 1e-9;
  for (const auto& s : series) {
    for (double v : s) {
      if (std::isfinite(v)) ymax = std::max(ymax, v), ymin = std::min(ymin, v);
    }
  }
  for (const auto& r : reference_lines) ymax = std::max(ymax, r.first);
  ymax *= 1.08;
  auto px = [&](double t, double y) {
    return cv::Point(kL + static_cast<int>(std::lround((t - t0) / (t1 - t0) * (kW - kL - kR))),
                     kT + static_cast<int>(std::lround((ymax - y) / (ymax - ymin) * (kH - kT - kB))));
  };
  const double ty = NiceLength((ymax - ymin) / 5.0);
  for (double y = std::ceil(ymin / ty) * ty; y <= ymax; y += ty) {
    cv::line(img, px(t0, y), px(t1, y), kLightGrey, 1);
    Text(img, fmt::format("{:g}", y), {8, px(t0, y).y + 5}, 0.4);
  }
  const double tt = NiceLength((t1 - t0) / 8.0);
  for (double t = std::ceil(t0 / tt) * tt; t <= t1; t += tt) {
    cv::line(img, px(t, ymin), px(t, ymax), kLightGrey, 1);
    Text(img, fmt::format("{:g}", t), px(t, ymin) + cv::Point(-10, 18), 0.4);
  }
  cv::rectangle(img, px(t0, ymax), px(t1, ymin), kBlack, 1);
  for (const auto& r : reference_lines) {
    for (double t = t0; t < t1; t += (t1 - t0) / 60) {
      cv::line(img, px(t, r.first), px(std::min(t + (t1 - t0) / 120, t1), r.first), kRed, 1);
    }
    Text(img, r.second, px(t0, r.first) + cv::Point(6, -5), 0.4, kRed);
  }
  const cv::Scalar colours[] = {kBlue, kGreen, kOrange, cv::Scalar(150, 0, 150), kGrey};
  int legend_w = 190;  // the legend's text column, widened to its longest label
  for (const auto& label : labels) {
    int baseline = 0;
    legend_w = std::max(legend_w, cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1,
                                                  &baseline).width + 8);
  }
  for (std::size_t c = 0; c < series.size(); ++c) {
    std::vector<cv::Point> pts;
    for (std::size_t i = 0; i < t_s.size() && i < series[c].size(); ++i) {
      if (std::isfinite(series[c][i])) pts.push_back(px(t_s[i], series[c][i]));
    }
    cv::polylines(img, pts, false, colours[c % 5], 1, cv::LINE_AA);
    if (pts.size() <= 20) {
      for (const auto& p : pts) cv::circle(img, p, 3, colours[c % 5], cv::FILLED, cv::LINE_AA);
    }
    if (c < labels.size()) {
      const int y = kT + 16 + 16 * static_cast<int>(c);
      cv::line(img, {kW - kR - legend_w - 30, y - 5}, {kW - kR - legend_w - 5, y - 5},
               colours[c % 5], 2);
      Text(img, labels[c], {kW - kR - legend_w, y}, 0.45);
    }
  }
  Text(img, title, {kL, 28}, 0.6);
  Text(img, x_label + "   " + y_label, {kL, kH - 10}, 0.45);
  return img;
}

std::string EncodePng(const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw std::runtime_error("PNG encoding failed");
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace wallflow::loop
