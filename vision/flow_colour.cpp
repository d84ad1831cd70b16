#include "vision/flow_colour.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace wallflow::vision {
namespace {

/// The Middlebury wheel: RGB, 55 entries (RY 15, YG 6, GC 4, CB 11, BM 13, MR 6).
std::vector<std::array<double, 3>> ColourWheel() {
  constexpr int RY = 15, YG = 6, GC = 4, CB = 11, BM = 13, MR = 6;
  std::vector<std::array<double, 3>> w;
  for (int i = 0; i < RY; ++i) w.push_back({255, 255.0 * i / RY, 0});
  for (int i = 0; i < YG; ++i) w.push_back({255 - 255.0 * i / YG, 255, 0});
  for (int i = 0; i < GC; ++i) w.push_back({0, 255, 255.0 * i / GC});
  for (int i = 0; i < CB; ++i) w.push_back({0, 255 - 255.0 * i / CB, 255});
  for (int i = 0; i < BM; ++i) w.push_back({255.0 * i / BM, 0, 255});
  for (int i = 0; i < MR; ++i) w.push_back({255, 0, 255 - 255.0 * i / MR});
  return w;
}

}  // namespace

cv::Mat FlowToColour(const cv::Mat& flow_px, const cv::Mat& valid, double max_magnitude_px) {
  if (flow_px.type() != CV_32FC2) throw std::invalid_argument("flow picture: flow must be CV_32FC2");
  if (!valid.empty() && (valid.type() != CV_8UC1 || valid.size() != flow_px.size())) {
    throw std::invalid_argument("flow picture: valid must be CV_8UC1 of the flow's size");
  }
  auto usable = [&](int r, int c) {
    const cv::Vec2f f = flow_px.at<cv::Vec2f>(r, c);
    return std::isfinite(f[0]) && std::isfinite(f[1]) && (valid.empty() || valid.at<std::uint8_t>(r, c));
  };
  double max_mag = max_magnitude_px;
  if (!(max_mag > 0.0)) {
    max_mag = 0.0;
    for (int r = 0; r < flow_px.rows; ++r)
      for (int c = 0; c < flow_px.cols; ++c)
        if (usable(r, c)) {
          const cv::Vec2f f = flow_px.at<cv::Vec2f>(r, c);
          max_mag = std::max(max_mag, double(std::hypot(f[0], f[1])));
        }
    if (max_mag == 0.0) max_mag = 1.0;
  }
  static const auto wheel = ColourWheel();
  const int n = int(wheel.size());
  cv::Mat out(flow_px.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int r = 0; r < flow_px.rows; ++r) {
    for (int c = 0; c < flow_px.cols; ++c) {
      if (!usable(r, c)) continue;
      const cv::Vec2f f = flow_px.at<cv::Vec2f>(r, c);
      const double u = f[0] / max_mag, v = f[1] / max_mag;
      const double rad = std::hypot(u, v);
      const double a = std::atan2(-v, -u) / 3.14159265358979323846;  // as colorcode.cpp
      const double fk = (a + 1.0) / 2.0 * (n - 1);
      const int k0 = int(fk), k1 = (k0 + 1) % n;
      const double t = fk - k0;
      cv::Vec3b& px = out.at<cv::Vec3b>(r, c);
      for (int b = 0; b < 3; ++b) {
        double col = ((1 - t) * wheel[k0][b] + t * wheel[k1][b]) / 255.0;
        col = rad <= 1.0 ? 1.0 - rad * (1.0 - col) : col * 0.75;  // out of range: darker
        px[2 - b] = std::uint8_t(std::lround(255.0 * col));      // RGB -> BGR
      }
    }
  }
  return out;
}

}  // namespace wallflow::vision
