#include "control/wall_follower_3d.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace wallflow::control {
namespace {

void Require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("WallFollower3DParams: " + what);
}

// |det| of the 2x2 normal matrix below this fraction of its trace^2 means the usable
// azimuths cannot separate the two kappa_y basis functions (e.g. a single orbit of
// quarter turns at the zeros of sin 2a).
constexpr double kDegenerateFitRatio = 1e-12;

}  // namespace

std::vector<double> BandQuadratureWeights(const SphereGrid& grid) {
  const std::size_t n = grid.n_elevation();
  std::vector<double> w(n);
  for (std::size_t j = 0; j < n; ++j) {
    // t_j = b_j + pi/2 = (j + 1/2) pi / n: Fejer's first-rule node x_j = -cos t_j = sin b_j.
    const double t = kPi * (static_cast<double>(j) + 0.5) / static_cast<double>(n);
    double s = 0.0;
    for (std::size_t k = 1; k <= n / 2; ++k) {
      const double kk = static_cast<double>(k);
      s += std::cos(2.0 * kk * t) / (4.0 * kk * kk - 1.0);
    }
    const double w_x = (2.0 / static_cast<double>(n)) * (1.0 - 2.0 * s);
    // dx = cos b db: the weight for db divides by cos b_j = sin t_j (> 0 off the poles).
    w[j] = w_x / std::sin(t);
  }
  return w;
}

double BandEdgeRad(const SphereGrid& grid, double half_width_rad) {
  if (!(half_width_rad > 0 && half_width_rad <= kPi / 2)) {
    throw std::invalid_argument("band half-width must be in (0, pi/2] rad, got " +
                                std::to_string(half_width_rad));
  }
  const std::size_t ne = grid.n_elevation();
  std::size_t inside = 0;
  double outer = 0.0;
  for (std::size_t j = 0; j < ne; ++j) {
    const double b = grid.beta_rad(j);
    if (std::abs(b) < half_width_rad) {
      ++inside;
      outer = std::max(outer, std::abs(b));
    }
  }
  if (inside < 4) {
    throw std::invalid_argument("band half-width " + std::to_string(half_width_rad) +
                                " rad keeps " + std::to_string(inside) + " of " +
                                std::to_string(ne) + " elevations; at least 4 are needed");
  }
  return std::min(kPi / 2, outer + 0.5 * grid.elevation_step_rad());
}

std::vector<double> BandQuadratureWeights(const SphereGrid& grid, double half_width_rad) {
  const double edge = BandEdgeRad(grid, half_width_rad);
  std::vector<double> w = BandQuadratureWeights(grid);
  if (edge >= kPi / 2) return w;
  // Work in x = sin b, where the band integrand of a plane is a polynomial: omega_j =
  // W_j cos b_j are Fejer's weights for dx. Keep those inside the window and add the
  // least-norm correction V^T (V V^T)^-1 (moments - V omega) that makes the rule exact
  // for 1, x, x^2, x^3 on [-X, X] (V_kj = (x_j / X)^k, scaled for conditioning).
  const double X = std::sin(edge);
  const std::size_t ne = grid.n_elevation();
  std::vector<std::size_t> in;
  for (std::size_t j = 0; j < ne; ++j) {
    if (std::abs(grid.beta_rad(j)) < edge) in.push_back(j);
  }
  Eigen::Matrix<double, 4, Eigen::Dynamic> V(4, static_cast<long>(in.size()));
  Eigen::VectorXd omega(static_cast<long>(in.size()));
  for (std::size_t c = 0; c < in.size(); ++c) {
    const double b = grid.beta_rad(in[c]);
    const double t = std::sin(b) / X;
    omega(static_cast<long>(c)) = w[in[c]] * std::cos(b);
    for (long k = 0; k < 4; ++k) V(k, static_cast<long>(c)) = std::pow(t, static_cast<double>(k));
  }
  // int_{-X}^{X} (x / X)^k dx = X (1 - (-1)^(k+1)) / (k + 1).
  const Eigen::Vector4d moments(2.0 * X, 0.0, 2.0 * X / 3.0, 0.0);
  const Eigen::Matrix4d VVt = V * V.transpose();
  const Eigen::VectorXd corrected =
      omega + V.transpose() * VVt.ldlt().solve(moments - V * omega);
  std::fill(w.begin(), w.end(), 0.0);
  for (std::size_t c = 0; c < in.size(); ++c) {
    w[in[c]] = corrected(static_cast<long>(c)) / std::cos(grid.beta_rad(in[c]));
  }
  return w;
}

BandShape BandShapeForEdge(double edge_rad) {
  if (!(edge_rad > 0 && edge_rad <= kPi / 2)) {
    throw std::invalid_argument("band edge must be in (0, pi/2] rad, got " +
                                std::to_string(edge_rad));
  }
  BandShape s;
  if (edge_rad >= kPi / 2) return s;  // the full band's exact 2/3, 2/3, 2
  const double X = std::sin(edge_rad), X2 = X * X;
  s.s3 = X - X * X2 / 3.0;
  s.j = 2.0 * X * X2 / 3.0;
  s.m = 2.0 / (1.0 - X2 / 3.0) - 1.0;
  return s;
}

SphereKappa ComputeKappa(const SphereFlow& flow, const std::vector<double>& weights) {
  return ComputeKappa(flow, weights, kPi / 2);
}

SphereKappa ComputeKappa(const SphereFlow& flow, const std::vector<double>& weights,
                         double band_edge_rad) {
  const SphereGrid& g = flow.grid;
  const std::size_t na = g.n_azimuth(), ne = g.n_elevation();
  if (flow.flow_B.size() != g.size() || flow.valid.size() != g.size()) {
    throw std::invalid_argument("SphereFlow: " + std::to_string(flow.flow_B.size()) +
                                " vectors and " + std::to_string(flow.valid.size()) +
                                " flags for a grid of " + std::to_string(g.size()));
  }
  if (weights.size() != ne) {
    throw std::invalid_argument("band weights: " + std::to_string(weights.size()) +
                                " for " + std::to_string(ne) + " elevations");
  }
  SphereKappa out;
  out.shape = BandShapeForEdge(band_edge_rad);
  out.kappa_S.assign(na, Eigen::Vector3d::Zero());
  out.usable.assign(na, 0);
  std::vector<std::uint8_t> band_ok(na, 1);
  for (std::size_t i = 0; i < na; ++i) {
    const std::size_t ia = g.antipode_azimuth(i);
    Eigen::Vector3d k = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < ne; ++j) {
      if (weights[j] == 0.0) continue;  // outside the window
      const std::size_t s = g.index(i, j), t = g.index(ia, ne - 1 - j);
      if (!flow.valid[s] || !flow.valid[t]) {
        band_ok[i] = 0;
        break;
      }
      if (!flow.flow_B[s].allFinite() || !flow.flow_B[t].allFinite()) {
        throw std::invalid_argument("SphereFlow: non-finite valid sample at azimuth " +
                                    std::to_string(flow.flow_B[s].allFinite() ? ia : i));
      }
      k += weights[j] * (flow.flow_B[s] - flow.flow_B[t]);
    }
    if (band_ok[i]) out.kappa_S[i] = k;
  }
  // Normal equations of the single-plane fit over the usable azimuths.
  double m11 = 0, m12 = 0, m22 = 0, r1 = 0, r2 = 0, mc = 0, rc = 0;
  for (std::size_t i = 0; i < na; ++i) {
    if (!band_ok[i] || !band_ok[g.quarter_azimuth(i)]) continue;
    out.usable[i] = 1;
    ++out.usable_count;
    const double a = g.alpha_rad(i);
    const double b1 = std::sin(a) * std::sin(2 * a), b2 = std::cos(a) * std::sin(2 * a);
    const double bc = std::cos(a);
    const Eigen::Vector3d& k = out.kappa_S[i];
    m11 += b1 * b1;
    m12 += b1 * b2;
    m22 += b2 * b2;
    r1 += b1 * k.y();
    r2 += b2 * k.y();
    mc += bc * bc;
    rc += bc * k.z();
  }
  if (out.usable_count == 0) return out;
  const double det = m11 * m22 - m12 * m12;
  const double tr = m11 + m22;
  if (!(std::abs(det) > kDegenerateFitRatio * tr * tr) || !(mc > 0)) return out;
  out.fit_a1 = (m22 * r1 - m12 * r2) / det;
  out.fit_a2 = (m11 * r2 - m12 * r1) / det;
  out.fit_c = rc / mc;
  out.theta_fit_rad = WrapTwoPi(std::atan2(out.fit_a2, out.fit_a1));
  // For one plane hypot(a1, a2) = s3 mu cos psi and c = j mu sin psi; tilt_ratio =
  // s3 / j is exactly 1 on the full band.
  const double tilt_ratio = out.shape.s3 / out.shape.j;
  out.psi_fit_rad = std::atan2(out.fit_c * tilt_ratio, std::hypot(out.fit_a1, out.fit_a2));
  if (out.usable_count == na) {
    // The paper's normalisation, mu3^2 = (4/pi^2)[(int cos a k_y)^2 + (int sin a k_y)^2
    // + (1/2 int cos a k_z)^2]; the azimuth sums are exact for these trigonometric
    // polynomials on the uniform grid.
    double cy = 0, sy = 0, cz = 0;
    for (std::size_t i = 0; i < na; ++i) {
      const double a = g.alpha_rad(i);
      cy += std::cos(a) * out.kappa_S[i].y();
      sy += std::sin(a) * out.kappa_S[i].y();
      cz += std::cos(a) * out.kappa_S[i].z();
    }
    const double da = g.azimuth_step_rad();
    cy *= da;
    sy *= da;
    cz *= da;
    // On a window, mu3 = s3 mu = hypot(s3 mu cos psi, (s3 / j) j mu sin psi).
    const double cz_s = cz * tilt_ratio;
    out.mu3_per_s = std::sqrt((4.0 / (kPi * kPi)) * (cy * cy + sy * sy + 0.25 * cz_s * cz_s));
  } else {
    const double c_s = out.fit_c * tilt_ratio;
    out.mu3_per_s = std::sqrt(out.fit_a1 * out.fit_a1 + out.fit_a2 * out.fit_a2 + c_s * c_s);
  }
  return out;
}

Eigen::Vector2d ReferenceLambdaXY(double alpha_rad, double theta_ref_rad, double psi_ref_rad,
                                  double m) {
  const double s = std::cos(psi_ref_rad) * std::sin(alpha_rad + theta_ref_rad);
  return {s * (std::cos(2 * alpha_rad) - m), s * std::sin(2 * alpha_rad)};
}

Eigen::Vector2d ShiftIdentityDiagonal(double alpha_rad, double m) {
  const double c2 = std::cos(2 * alpha_rad);
  return {(m - c2) / (m + c2), -1.0};
}

CostAndQ3D EvaluateReference3D(const SphereGrid& grid, const SphereKappa& kappa,
                               double theta_ref_rad, double psi_ref_rad) {
  if (kappa.kappa_S.size() != grid.n_azimuth() || kappa.usable.size() != grid.n_azimuth()) {
    throw std::invalid_argument("SphereKappa: " + std::to_string(kappa.kappa_S.size()) +
                                " azimuths for a grid of " + std::to_string(grid.n_azimuth()));
  }
  if (!(kappa.mu3_per_s > 0)) {
    throw std::invalid_argument("SphereKappa: mu3 must be > 0, got " +
                                std::to_string(kappa.mu3_per_s));
  }
  const double inv_mu3 = 1.0 / kappa.mu3_per_s;
  CostAndQ3D out;
  for (std::size_t i = 0; i < grid.n_azimuth(); ++i) {
    if (!kappa.usable[i]) continue;
    const double a = grid.alpha_rad(i);
    const Eigen::Vector2d lam = kappa.kappa_S[i].head<2>() * inv_mu3;
    const Eigen::Vector2d lam_quarter =
        kappa.kappa_S[grid.quarter_azimuth(i)].head<2>() * inv_mu3;
    const double m = kappa.shape.m;
    const Eigen::Vector2d dlam = ShiftIdentityDiagonal(a, m).cwiseProduct(lam_quarter);
    const Eigen::Vector2d r = lam - ReferenceLambdaXY(a, theta_ref_rad, psi_ref_rad, m);
    out.cost += 0.5 * r.squaredNorm();
    out.q -= r.dot(dlam);
  }
  out.cost *= grid.azimuth_step_rad();
  out.q *= grid.azimuth_step_rad();
  return out;
}

WallFollower3D::WallFollower3D(const SphereGrid& grid, const WallFollower3DParams& p)
    : grid_(grid), params_(p), weights_(BandQuadratureWeights(grid, p.band_half_width_rad)),
      band_edge_rad_(BandEdgeRad(grid, p.band_half_width_rad)) {
  Require(std::isfinite(p.psi_ref_rad) && std::abs(p.psi_ref_rad) < kPi / 2,
          "psi_ref_rad must satisfy |psi_ref| < pi/2, got " + std::to_string(p.psi_ref_rad));
  Require(std::isfinite(p.mu_ref_per_s) && p.mu_ref_per_s > 0,
          "mu_ref_per_s must be > 0, got " + std::to_string(p.mu_ref_per_s));
  Require(std::isfinite(p.gain_k_s) && p.gain_k_s > 0,
          "gain_k_s must be > 0, got " + std::to_string(p.gain_k_s));
  Require(std::isfinite(p.steering_gain_per_s) && p.steering_gain_per_s > 0,
          "steering_gain_per_s must be > 0, got " + std::to_string(p.steering_gain_per_s));
  Require(p.max_rate_rad_per_s > 0 && !std::isnan(p.max_rate_rad_per_s),
          "max_rate_rad_per_s must be > 0, got " + std::to_string(p.max_rate_rad_per_s));
  Require(std::isfinite(p.min_mu_per_s) && p.min_mu_per_s >= 0,
          "min_mu_per_s must be >= 0, got " + std::to_string(p.min_mu_per_s));
  Require(p.min_usable_fraction > 0 && p.min_usable_fraction <= 1,
          "min_usable_fraction must be in (0, 1], got " + std::to_string(p.min_usable_fraction));
}

Command3D WallFollower3D::Update(const SphereFlow& flow) const {
  if (flow.grid.n_azimuth() != grid_.n_azimuth() ||
      flow.grid.n_elevation() != grid_.n_elevation()) {
    throw std::invalid_argument(
        "WallFollower3D: flow grid " + std::to_string(flow.grid.n_azimuth()) + "x" +
        std::to_string(flow.grid.n_elevation()) + " differs from the controller's " +
        std::to_string(grid_.n_azimuth()) + "x" + std::to_string(grid_.n_elevation()));
  }
  const SphereKappa k = ComputeKappa(flow, weights_, band_edge_rad_);
  Command3D c;
  c.usable_fraction =
      static_cast<double>(k.usable_count) / static_cast<double>(grid_.n_azimuth());
  c.mu3_per_s = k.mu3_per_s;
  // 1 / s3, exactly 1.5 on the full band.
  const double inv_s3 = band_edge_rad_ >= kPi / 2 ? 1.5 : 1.0 / k.shape.s3;
  c.mu_per_s = inv_s3 * k.mu3_per_s;
  c.mu_in_plane_per_s = inv_s3 * std::hypot(k.fit_a1, k.fit_a2);
  c.theta_fit_rad = k.theta_fit_rad;
  c.psi_fit_rad = k.psi_fit_rad;
  if (c.usable_fraction < params_.min_usable_fraction || !(c.mu_per_s > params_.min_mu_per_s)) {
    return c;
  }
  c.flow_available = true;
  c.psi_ref_rad =
      params_.psi_reference == PsiReference::kFitted ? k.psi_fit_rad : params_.psi_ref_rad;
  PlaneSide side = params_.side;
  if (side == PlaneSide::kAuto) {
    const double e_left = EvaluateReference3D(grid_, k, 0.0, c.psi_ref_rad).cost;
    const double e_right = EvaluateReference3D(grid_, k, kPi, c.psi_ref_rad).cost;
    side = e_right < e_left ? PlaneSide::kRight : PlaneSide::kLeft;
  }
  c.side = side;
  const double m = params_.distance_measure == DistanceMeasure::kInPlane ? c.mu_in_plane_per_s
                                                                         : c.mu_per_s;
  const double offset =
      params_.distance_control ? std::atan(params_.gain_k_s * (params_.mu_ref_per_s - m)) : 0.0;
  c.theta_ref_rad = WrapTwoPi(side == PlaneSide::kLeft ? offset : kPi - offset);
  const CostAndQ3D e = EvaluateReference3D(grid_, k, c.theta_ref_rad, c.psi_ref_rad);
  c.cost = e.cost;
  c.q = e.q;
  c.rate_rad_per_s = std::clamp(params_.steering_gain_per_s * e.q, -params_.max_rate_rad_per_s,
                                params_.max_rate_rad_per_s);
  return c;
}

}  // namespace wallflow::control
