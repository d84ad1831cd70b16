// Camera models: pixel <-> ray, and the projection Jacobian, for every spec in
// vision/camera_model.h. All radial models (fisheye, pinhole, Kannala-Brandt)
// share one code path: u = cx + fx d(theta) (-y/s), v = cy + fy d(theta) (-z/s)
// where theta is the angle off the optical axis +x_C, s = |(y, z)| and d(theta)
// the model's normalised radial function (pinhole: tan(theta)). The image's
// right is -y_C and its down is -z_C, as the FLU camera frame requires.
#include "vision/camera_model.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/frames.h"
#include "vision/calibration_file.h"

namespace wallflow::vision {
namespace {

constexpr int kMaxResolution = 16384;
constexpr double kDegToRad = kPi / 180.0;

[[noreturn]] void Fail(const std::string& spec, const std::string& what) {
  throw std::invalid_argument("camera spec '" + spec + "': " + what);
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t pos = s.find(sep, start);
    parts.push_back(s.substr(start, pos == std::string::npos ? std::string::npos : pos - start));
    if (pos == std::string::npos) break;
    start = pos + 1;
  }
  return parts;
}

int ParseSide(const std::string& spec, const std::string& text, const std::string& whole) {
  if (text.empty() || text.size() > 6 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    Fail(spec, "resolution '" + whole + "' must be WxH with integers 1.." +
                   std::to_string(kMaxResolution));
  }
  const int value = std::stoi(text);
  if (value < 1 || value > kMaxResolution) {
    Fail(spec, "resolution '" + whole + "': each side must be 1.." +
                   std::to_string(kMaxResolution) + ", got " + text);
  }
  return value;
}

void ParseResolution(const std::string& spec, const std::string& text, int* width, int* height) {
  const auto x = text.find('x');
  if (x == std::string::npos) {
    Fail(spec, "resolution '" + text + "' must be WxH, e.g. 512x256");
  }
  *width = ParseSide(spec, text.substr(0, x), text);
  *height = ParseSide(spec, text.substr(x + 1), text);
}

/// Field of view in degrees (an optional "deg" suffix), returned in radians.
double ParseFovRad(const std::string& spec, const std::string& text, const std::string& name) {
  std::string number = text;
  if (number.size() > 3 && number.substr(number.size() - 3) == "deg") {
    number.resize(number.size() - 3);
  }
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(number.c_str(), &end);
  if (number.empty() || end != number.c_str() + number.size() || errno != 0 ||
      !std::isfinite(value)) {
    Fail(spec, name + " '" + text + "' is not a number of degrees");
  }
  return value * kDegToRad;
}

void CheckFov(const std::string& spec, const std::string& text, const std::string& name,
              double fov_rad, double max_deg, bool max_inclusive) {
  const double deg = fov_rad / kDegToRad;
  const bool ok = deg > 0.0 && (max_inclusive ? deg <= max_deg : deg < max_deg);
  if (!ok) {
    Fail(spec, name + " '" + text + "' must be in (0, " + std::to_string(int(max_deg)) +
                   (max_inclusive ? "]" : ")") + " degrees");
  }
}

bool IsRadial(Projection p) {
  return p != Projection::kEquirect && p != Projection::kCylinder;
}

/// Normalised radial function d(theta) and its derivative.
struct Radial {
  Projection projection;
  const std::array<double, 4>* k;

  double d(double theta) const {
    switch (projection) {
      case Projection::kEquidistant: return theta;
      case Projection::kEquisolid: return 2.0 * std::sin(0.5 * theta);
      case Projection::kStereographic: return 2.0 * std::tan(0.5 * theta);
      case Projection::kOrthographic: return std::sin(theta);
      case Projection::kPinhole: return std::tan(theta);
      case Projection::kKannalaBrandt: {
        const double t2 = theta * theta;
        return theta * (1.0 + t2 * ((*k)[0] + t2 * ((*k)[1] + t2 * ((*k)[2] + t2 * (*k)[3]))));
      }
      default: return theta;
    }
  }
  double dd(double theta) const {
    switch (projection) {
      case Projection::kEquidistant: return 1.0;
      case Projection::kEquisolid: return std::cos(0.5 * theta);
      case Projection::kStereographic: {
        const double c = std::cos(0.5 * theta);
        return 1.0 / (c * c);
      }
      case Projection::kOrthographic: return std::cos(theta);
      case Projection::kPinhole: {
        const double c = std::cos(theta);
        return 1.0 / (c * c);
      }
      case Projection::kKannalaBrandt: {
        const double t2 = theta * theta;
        return 1.0 + t2 * (3.0 * (*k)[0] +
                           t2 * (5.0 * (*k)[1] + t2 * (7.0 * (*k)[2] + t2 * 9.0 * (*k)[3])));
      }
      default: return 1.0;
    }
  }
  /// theta in [0, theta_max] with d(theta) = r; r must be in [0, d(theta_max)].
  double Inverse(double r, double theta_max) const {
    switch (projection) {
      case Projection::kEquidistant: return r;
      case Projection::kEquisolid: return 2.0 * std::asin(std::min(1.0, 0.5 * r));
      case Projection::kStereographic: return 2.0 * std::atan(0.5 * r);
      case Projection::kOrthographic: return std::asin(std::min(1.0, r));
      case Projection::kPinhole: return std::atan(r);
      default: break;
    }
    // Kannala-Brandt: d is increasing on [0, theta_max]; safeguarded Newton.
    double lo = 0.0, hi = theta_max, theta = std::min(r, theta_max);
    for (int i = 0; i < 60; ++i) {
      const double f = d(theta) - r;
      if (f > 0.0) hi = theta; else lo = theta;
      const double slope = dd(theta);
      double next = slope > 0.0 ? theta - f / slope : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (std::abs(next - theta) < 1e-15) return next;
      theta = next;
    }
    return theta;
  }
};

/// Largest off-axis angle up to which a Kannala-Brandt d(theta) keeps increasing
/// (capped at pi): beyond it two angles share one image radius.
double KannalaBrandtThetaMax(const Radial& radial) {
  constexpr int kSteps = 100000;
  for (int i = 1; i <= kSteps; ++i) {
    const double theta = kPi * i / kSteps;
    if (!(radial.dd(theta) > 0.0)) return kPi * (i - 1) / kSteps;
  }
  return kPi;
}

bool InsideImage(const Eigen::Vector2d& uv, int width, int height) {
  return uv.x() >= 0.0 && uv.x() <= width && uv.y() >= 0.0 && uv.y() <= height;
}

}  // namespace

CameraModel CameraModel::Parse(const std::string& spec) {
  CameraModel m;
  m.spec_ = spec;
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);

  if (kind == "kb") {
    if (colon == std::string::npos || colon + 1 == spec.size()) {
      Fail(spec, "expected kb:FILE (an OpenCV fisheye calibration YAML)");
    }
    const std::string file = spec.substr(colon + 1);
    if (!std::filesystem::is_regular_file(file)) {
      Fail(spec, "calibration file '" + file + "' does not exist");
    }
    KbCalibration calib;
    try {
      calib = ReadKbCalibration(file);
    } catch (const std::invalid_argument& e) {
      Fail(spec, e.what());
    }
    const int w = calib.width, h = calib.height;
    if (w < 1 || w > kMaxResolution || h < 1 || h > kMaxResolution) {
      Fail(spec, file + ": image_width and image_height must be integers 1.." +
                     std::to_string(kMaxResolution) + ", got " + std::to_string(w) + "x" +
                     std::to_string(h));
    }
    m.projection_ = Projection::kKannalaBrandt;
    m.width_ = w;
    m.height_ = h;
    m.focal_xy_px_ = {calib.fx, calib.fy};
    m.principal_px_ = {calib.cx, calib.cy};
    if (!(m.focal_xy_px_.x() > 0.0 && m.focal_xy_px_.y() > 0.0 &&
          std::isfinite(m.focal_xy_px_.x()) && std::isfinite(m.focal_xy_px_.y()))) {
      Fail(spec, file + ": camera_matrix focal lengths must be positive");
    }
    if (!m.principal_px_.allFinite()) Fail(spec, file + ": principal point not finite");
    m.kb_k_ = calib.k;
    for (const double k : m.kb_k_) {
      if (!std::isfinite(k)) Fail(spec, file + ": distortion coefficient not finite");
    }
    m.fov_rad_ = 2.0 * KannalaBrandtThetaMax(Radial{m.projection_, &m.kb_k_});
    if (!(m.fov_rad_ > 0.0)) Fail(spec, file + ": distortion leaves no valid field of view");
    m.focal_px_ = m.focal_xy_px_.x();
    return m;
  }

  const std::vector<std::string> parts = Split(spec, ':');
  auto expect_parts = [&](std::size_t n, const char* form) {
    if (parts.size() != n) Fail(spec, std::string("expected ") + form);
  };
  if (kind == "equirect") {
    expect_parts(2, "equirect:WxH");
    m.projection_ = Projection::kEquirect;
    ParseResolution(spec, parts[1], &m.width_, &m.height_);
    m.fov_rad_ = kTwoPi;
  } else if (kind == "cylinder") {
    expect_parts(3, "cylinder:WxH:VFOV (VFOV in degrees, < 180)");
    m.projection_ = Projection::kCylinder;
    ParseResolution(spec, parts[1], &m.width_, &m.height_);
    m.fov_rad_ = ParseFovRad(spec, parts[2], "vertical field of view");
    CheckFov(spec, parts[2], "vertical field of view", m.fov_rad_, 180.0, false);
    m.focal_px_ = 0.5 * m.height_ / std::tan(0.5 * m.fov_rad_);
  } else if (kind == "pinhole") {
    expect_parts(3, "pinhole:WxH:HFOV (HFOV in degrees, < 180)");
    m.projection_ = Projection::kPinhole;
    ParseResolution(spec, parts[1], &m.width_, &m.height_);
    m.fov_rad_ = ParseFovRad(spec, parts[2], "horizontal field of view");
    CheckFov(spec, parts[2], "horizontal field of view", m.fov_rad_, 180.0, false);
    m.focal_px_ = 0.5 * m.width_ / std::tan(0.5 * m.fov_rad_);
  } else if (kind == "fisheye") {
    expect_parts(4, "fisheye:WxH:FOV:MODEL (MODEL equidistant|equisolid|stereographic|orthographic)");
    ParseResolution(spec, parts[1], &m.width_, &m.height_);
    const std::string& model = parts[3];
    m.fov_rad_ = ParseFovRad(spec, parts[2], "field of view");
    if (model == "equidistant") {
      m.projection_ = Projection::kEquidistant;
      CheckFov(spec, parts[2], "field of view", m.fov_rad_, 360.0, true);
    } else if (model == "equisolid") {
      m.projection_ = Projection::kEquisolid;
      CheckFov(spec, parts[2], "field of view", m.fov_rad_, 360.0, true);
    } else if (model == "stereographic") {
      m.projection_ = Projection::kStereographic;
      CheckFov(spec, parts[2], "field of view", m.fov_rad_, 360.0, false);
    } else if (model == "orthographic") {
      m.projection_ = Projection::kOrthographic;
      CheckFov(spec, parts[2], "field of view", m.fov_rad_, 180.0, true);
    } else {
      Fail(spec, "unknown fisheye model '" + model +
                     "' (known: equidistant, equisolid, stereographic, orthographic)");
    }
    const double r_max_px = 0.5 * std::min(m.width_, m.height_);
    m.focal_px_ = r_max_px / Radial{m.projection_, &m.kb_k_}.d(0.5 * m.fov_rad_);
  } else {
    Fail(spec, "unknown camera model '" + kind +
                   "' (known: equirect:WxH, cylinder:WxH:VFOV, fisheye:WxH:FOV:MODEL, kb:FILE, "
                   "pinhole:WxH:HFOV)");
  }
  if (IsRadial(m.projection_)) {
    m.focal_xy_px_ = {m.focal_px_, m.focal_px_};
    m.principal_px_ = {0.5 * m.width_, 0.5 * m.height_};
  }
  return m;
}

bool CameraModel::wraps_horizontally() const {
  return projection_ == Projection::kEquirect || projection_ == Projection::kCylinder;
}

namespace {
/// Largest angle off the optical axis that a radial model maps.
double ThetaMax(Projection p, double fov_rad) {
  // The pinhole is limited by its image rectangle, not by an angle; tan needs < 90.
  return p == Projection::kPinhole ? 0.5 * kPi : 0.5 * fov_rad;
}
}  // namespace

std::optional<Eigen::Vector3d> CameraModel::PixelToRay(const Eigen::Vector2d& uv) const {
  if (!uv.allFinite()) return std::nullopt;
  const double w = width_, h = height_;
  switch (projection_) {
    case Projection::kEquirect: {
      if (uv.y() < 0.0 || uv.y() > h) return std::nullopt;
      const double alpha = kPi * (1.0 - 2.0 * uv.x() / w);
      const double beta = kPi * (0.5 - uv.y() / h);
      return RayFromAzimuthElevation(alpha, beta);
    }
    case Projection::kCylinder: {
      if (uv.y() < 0.0 || uv.y() > h) return std::nullopt;
      const double alpha = kPi * (1.0 - 2.0 * uv.x() / w);
      const double tan_beta = (0.5 * h - uv.y()) / focal_px_;
      return Eigen::Vector3d(std::cos(alpha), std::sin(alpha), tan_beta).normalized();
    }
    default: break;
  }
  if (!InsideImage(uv, width_, height_)) return std::nullopt;
  const Radial radial{projection_, &kb_k_};
  const double theta_max = ThetaMax(projection_, fov_rad_);
  const double xn = (uv.x() - principal_px_.x()) / focal_xy_px_.x();
  const double yn = (uv.y() - principal_px_.y()) / focal_xy_px_.y();
  const double rd = std::sqrt(xn * xn + yn * yn);
  if (rd == 0.0) return Eigen::Vector3d::UnitX();
  if (projection_ != Projection::kPinhole && rd > radial.d(theta_max) * (1.0 + 1e-12)) {
    return std::nullopt;
  }
  const double theta = radial.Inverse(rd, theta_max);
  const double st = std::sin(theta);
  return Eigen::Vector3d(std::cos(theta), -st * xn / rd, -st * yn / rd);
}

std::optional<Eigen::Vector2d> CameraModel::RayToPixel(const Eigen::Vector3d& ray_C) const {
  const double n = ray_C.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return std::nullopt;
  const double x = ray_C.x(), y = ray_C.y(), z = ray_C.z();
  const double w = width_, h = height_;
  switch (projection_) {
    case Projection::kEquirect: {
      const double alpha = std::atan2(y, x);
      const double beta = std::atan2(z, std::sqrt(x * x + y * y));
      double u = 0.5 * w * (1.0 - alpha / kPi);
      if (u >= w) u -= w;
      if (u < 0.0) u += w;
      return Eigen::Vector2d(u, h * (0.5 - beta / kPi));
    }
    case Projection::kCylinder: {
      const double rho = std::sqrt(x * x + y * y);
      if (rho == 0.0) return std::nullopt;
      const double alpha = std::atan2(y, x);
      double u = 0.5 * w * (1.0 - alpha / kPi);
      if (u >= w) u -= w;
      if (u < 0.0) u += w;
      const double v = 0.5 * h - focal_px_ * z / rho;
      if (v < 0.0 || v > h) return std::nullopt;
      return Eigen::Vector2d(u, v);
    }
    default: break;
  }
  const double s = std::sqrt(y * y + z * z);
  const double theta = std::atan2(s, x);
  const double theta_max = ThetaMax(projection_, fov_rad_);
  if (projection_ == Projection::kPinhole ? !(theta < theta_max) : theta > theta_max + 1e-12) {
    return std::nullopt;
  }
  const double rd = Radial{projection_, &kb_k_}.d(theta);
  // On the axis s = 0: theta = 0 maps to the centre; theta = pi (a 360 degree
  // fisheye looking straight back) is the whole rim, and any rim point will do.
  const double ex = s > 0.0 ? -y / s : 1.0;
  const double ey = s > 0.0 ? -z / s : 0.0;
  const Eigen::Vector2d uv(principal_px_.x() + focal_xy_px_.x() * rd * ex,
                           principal_px_.y() + focal_xy_px_.y() * rd * ey);
  if (!InsideImage(uv, width_, height_)) return std::nullopt;
  return uv;
}

Eigen::Matrix<double, 2, 3> CameraModel::ProjectionJacobian(const Eigen::Vector3d& ray_C) const {
  Eigen::Matrix<double, 2, 3> J = Eigen::Matrix<double, 2, 3>::Zero();
  const double x = ray_C.x(), y = ray_C.y(), z = ray_C.z();
  const double w = width_, h = height_;
  const double rho2 = x * x + y * y;
  const double rho = std::sqrt(rho2);
  const double n2 = rho2 + z * z;
  switch (projection_) {
    case Projection::kEquirect:
    case Projection::kCylinder: {
      if (rho2 == 0.0) return J;  // At the poles azimuth is undefined.
      // u = (W/2)(1 - alpha/pi), alpha = atan2(y, x).
      const double du_dalpha = -0.5 * w / kPi;
      J(0, 0) = du_dalpha * (-y / rho2);
      J(0, 1) = du_dalpha * (x / rho2);
      if (projection_ == Projection::kEquirect) {
        // v = H (1/2 - beta/pi), beta = atan2(z, rho).
        const double dv_dbeta = -h / kPi;
        J(1, 0) = dv_dbeta * (-z * x / (rho * n2));
        J(1, 1) = dv_dbeta * (-z * y / (rho * n2));
        J(1, 2) = dv_dbeta * (rho / n2);
      } else {
        // v = H/2 - f z / rho.
        const double rho3 = rho2 * rho;
        J(1, 0) = focal_px_ * z * x / rho3;
        J(1, 1) = focal_px_ * z * y / rho3;
        J(1, 2) = -focal_px_ / rho;
      }
      return J;
    }
    default: break;
  }
  const Radial radial{projection_, &kb_k_};
  const double fx = focal_xy_px_.x(), fy = focal_xy_px_.y();
  const double s2 = y * y + z * z;
  const double s = std::sqrt(s2);
  if (s < 1e-9 * std::sqrt(n2)) {
    // On the axis every model behaves like a pinhole: d(theta) ~ theta ~ s / x.
    if (x > 0.0) {
      J(0, 1) = -fx / x;
      J(1, 2) = -fy / x;
    }
    return J;
  }
  const double theta = std::atan2(s, x);
  const double d = radial.d(theta), dd = radial.dd(theta);
  // dtheta/d(x, y, z).
  const Eigen::RowVector3d dtheta(-s / n2, x * y / (s * n2), x * z / (s * n2));
  // d(-y/s) and d(-z/s).
  const double s3 = s2 * s;
  const Eigen::RowVector3d dex(0.0, -z * z / s3, y * z / s3);
  const Eigen::RowVector3d dey(0.0, y * z / s3, -y * y / s3);
  J.row(0) = fx * (dd * (-y / s) * dtheta + d * dex);
  J.row(1) = fy * (dd * (-z / s) * dtheta + d * dey);
  return J;
}

}  // namespace wallflow::vision
