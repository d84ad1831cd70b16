#include "apps/io/plots_3d.h"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace wallflow::loop {
namespace {

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kLightGrey(225, 225, 225),
    kRed(0, 0, 230), kBlue(200, 90, 0), kBrown(60, 110, 150), kSand(170, 205, 225);

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, kBlack, 1, cv::LINE_AA);
}

double NiceStep(double target) {
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * p >= target * 0.7) return m * p;
  }
  return 10.0 * p;
}

}  // namespace

cv::Mat DrawSideView(const std::vector<double>& s_m, const std::vector<double>& z_m,
                     const std::vector<double>& g_m, const std::vector<double>& col_s_m,
                     const std::vector<double>& col_z_m, const std::string& title) {
  if (z_m.size() != s_m.size() || g_m.size() != s_m.size() || col_z_m.size() != col_s_m.size()) {
    throw std::invalid_argument("DrawSideView: series of different lengths");
  }
  constexpr int kW = 900, kH = 600, kL = 70, kR = 30, kT = 45, kB = 50;
  cv::Mat img(kH, kW, CV_8UC3, kWhite);
  double s1 = 1.0, zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (std::size_t i = 0; i < s_m.size(); ++i) {
    s1 = std::max(s1, s_m[i]);
    for (double v : {z_m[i], g_m[i]}) {
      if (std::isfinite(v)) zmin = std::min(zmin, v), zmax = std::max(zmax, v);
    }
  }
  if (!(zmax > zmin)) zmin = 0.0, zmax = 1.0;
  const double pad = 0.08 * (zmax - zmin);
  zmin -= pad;
  zmax += pad;
  auto px = [&](double s, double z) {
    return cv::Point(kL + static_cast<int>(std::lround(s / s1 * (kW - kL - kR))),
                     kT + static_cast<int>(std::lround((zmax - z) / (zmax - zmin) * (kH - kT - kB))));
  };
  // Ground: one filled column per path point, down to the frame.
  for (std::size_t i = 0; i + 1 < s_m.size(); ++i) {
    if (!std::isfinite(g_m[i]) || !std::isfinite(g_m[i + 1])) continue;
    const std::vector<cv::Point> poly{px(s_m[i], std::max(g_m[i], zmin)),
                                      px(s_m[i + 1], std::max(g_m[i + 1], zmin)),
                                      px(s_m[i + 1], zmin), px(s_m[i], zmin)};
    cv::fillConvexPoly(img, poly, kSand, cv::LINE_AA);
  }
  const double tz = NiceStep((zmax - zmin) / 6.0);
  for (double z = std::ceil(zmin / tz) * tz; z <= zmax; z += tz) {
    cv::line(img, px(0, z), px(s1, z), kLightGrey, 1);
    Text(img, fmt::format("{:g}", std::abs(z) < 1e-9 * tz ? 0.0 : z), {8, px(0, z).y + 5}, 0.4);
  }
  const double ts = NiceStep(s1 / 8.0);
  for (double s = 0; s <= s1; s += ts) {
    cv::line(img, px(s, zmin), px(s, zmax), kLightGrey, 1);
    Text(img, fmt::format("{:g}", s), px(s, zmin) + cv::Point(-10, 18), 0.4);
  }
  std::vector<cv::Point> ground, path;
  auto flush_ground = [&] {
    if (ground.size() > 1) cv::polylines(img, ground, false, kBrown, 2, cv::LINE_AA);
    ground.clear();
  };
  for (std::size_t i = 0; i < s_m.size(); ++i) {
    if (std::isfinite(g_m[i])) {
      ground.push_back(px(s_m[i], g_m[i]));
    } else {
      flush_ground();
    }
    if (std::isfinite(z_m[i])) path.push_back(px(s_m[i], z_m[i]));
  }
  flush_ground();
  if (path.size() > 1) cv::polylines(img, path, false, kBlue, 2, cv::LINE_AA);
  for (std::size_t i = 0; i < col_s_m.size(); ++i) {
    const cv::Point c = px(col_s_m[i], col_z_m[i]);
    cv::line(img, c + cv::Point(-6, -6), c + cv::Point(6, 6), kRed, 2);
    cv::line(img, c + cv::Point(-6, 6), c + cv::Point(6, -6), kRed, 2);
  }
  cv::rectangle(img, px(0, zmax), px(s1, zmin), kBlack, 1);
  cv::line(img, {kW - kR - 230, kT + 16}, {kW - kR - 205, kT + 16}, kBlue, 2);
  Text(img, "vehicle z", {kW - kR - 200, kT + 21});
  cv::line(img, {kW - kR - 230, kT + 34}, {kW - kR - 205, kT + 34}, kBrown, 2);
  Text(img, "surface below", {kW - kR - 200, kT + 39});
  Text(img, title, {kL, 28}, 0.6);
  Text(img, "side view: distance travelled (m)   height z (m)", {kL, kH - 10});
  return img;
}

cv::Mat SideBySide(const cv::Mat& left, const cv::Mat& right) {
  if (left.type() != CV_8UC3 || right.type() != CV_8UC3) {
    throw std::invalid_argument("SideBySide: expected two 8-bit BGR images");
  }
  cv::Mat out(std::max(left.rows, right.rows), left.cols + right.cols, CV_8UC3, kWhite);
  left.copyTo(out(cv::Rect(0, 0, left.cols, left.rows)));
  right.copyTo(out(cv::Rect(left.cols, 0, right.cols, right.rows)));
  return out;
}

}  // namespace wallflow::loop
