#include "control/vehicle_3d.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "control/frames.h"

namespace wallflow::control {
namespace {

// sin(x)/x; the series below |x| < 1e-4 is exact to rounding (next term x^4/120).
double Sinc(double x) {
  if (std::abs(x) < 1e-4) return 1.0 - x * x / 6.0;
  return std::sin(x) / x;
}

// int_0^T cos(c + w t) dt and int_0^T sin(c + w t) dt, without cancellation for small w.
double IntCos(double c, double w, double t) { return t * std::cos(c + 0.5 * w * t) * Sinc(0.5 * w * t); }
double IntSin(double c, double w, double t) { return t * std::sin(c + 0.5 * w * t) * Sinc(0.5 * w * t); }

}  // namespace

Vehicle3D::Vehicle3D(double speed_m_per_s) : speed_m_per_s_(speed_m_per_s) {
  if (!std::isfinite(speed_m_per_s) || speed_m_per_s < 0) {
    throw std::invalid_argument("vehicle speed must be finite and >= 0 m/s, got " +
                                std::to_string(speed_m_per_s));
  }
}

Vehicle3DState Vehicle3D::Step(const Vehicle3DState& s, const Vehicle3DInput& u,
                               double dt_s) const {
  if (!std::isfinite(dt_s) || dt_s < 0) {
    throw std::invalid_argument("time step must be finite and >= 0 s, got " + std::to_string(dt_s));
  }
  if (!s.p_W.allFinite() || !std::isfinite(s.yaw_rad) || !std::isfinite(s.pitch_rad) ||
      !std::isfinite(u.yaw_rate_rad_per_s) || !std::isfinite(u.pitch_rate_rad_per_s)) {
    throw std::invalid_argument("Vehicle3D::Step: non-finite state or input");
  }
  const double v = speed_m_per_s_, a = u.yaw_rate_rad_per_s, b = u.pitch_rate_rad_per_s;
  const double y0 = s.yaw_rad, p0 = s.pitch_rad;
  // cos p cos y = (cos(p + y) + cos(p - y)) / 2, cos p sin y = (sin(y + p) + sin(y - p)) / 2.
  Vehicle3DState out;
  out.p_W = s.p_W + Eigen::Vector3d(
                        0.5 * v * (IntCos(p0 + y0, a + b, dt_s) + IntCos(p0 - y0, b - a, dt_s)),
                        0.5 * v * (IntSin(y0 + p0, a + b, dt_s) + IntSin(y0 - p0, a - b, dt_s)),
                        v * IntSin(p0, b, dt_s));
  out.yaw_rad = WrapPi(y0 + a * dt_s);
  out.pitch_rad = p0 + b * dt_s;
  return out;
}

Eigen::Matrix3d Vehicle3D::Orientation_WB(const Vehicle3DState& s) {
  const double cy = std::cos(s.yaw_rad), sy = std::sin(s.yaw_rad);
  const double cp = std::cos(s.pitch_rad), sp = std::sin(s.pitch_rad);
  Eigen::Matrix3d R_z, R_y;
  R_z << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
  // R_y(-pitch): rotates +x towards +z for pitch > 0 (nose up).
  R_y << cp, 0, -sp, 0, 1, 0, sp, 0, cp;
  return R_z * R_y;
}

Eigen::Vector3d Vehicle3D::Velocity_W(const Vehicle3DState& s) const {
  const double cp = std::cos(s.pitch_rad);
  return speed_m_per_s_ *
         Eigen::Vector3d(cp * std::cos(s.yaw_rad), cp * std::sin(s.yaw_rad), std::sin(s.pitch_rad));
}

}  // namespace wallflow::control
