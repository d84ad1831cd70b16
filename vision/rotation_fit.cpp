#include "vision/rotation_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace wallflow::vision {
namespace {

constexpr std::size_t kMinFitSamples = 50;
constexpr int kAlternations = 6;

/// Normal equations of J(w) = sum_i (y_i - a_i . w)^2 over the kept samples.
RotationFit Accumulate(const std::vector<Eigen::Vector3d>& a, const std::vector<double>& y,
                       const std::vector<std::uint8_t>& keep) {
  RotationFit f;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!keep[i]) continue;
    f.H += a[i] * a[i].transpose();
    f.b += y[i] * a[i];
    f.c += y[i] * y[i];
    ++f.samples;
  }
  if (f.samples >= kMinFitSamples) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(f.H);
    if (eig.eigenvalues()(0) > 1e-6 * std::max(eig.eigenvalues()(2), 1e-300)) {
      f.w_fit_C = f.H.ldlt().solve(f.b);
      f.ok = f.w_fit_C.allFinite();
    }
  }
  if (!f.ok) f.w_fit_C.setZero();
  return f;
}

/// Rows of the epipolar residual for translation direction v: n_i = unit
/// (r_i x v), y_i = n_i . d_i, a_i = dt (n_i x r_i) (n . (r x w) = w . (n x r)).
/// Samples within ~3 degrees of the focus of expansion (|r x v| < 0.05) carry no
/// direction and are left out.
void EpipolarRows(const std::vector<Eigen::Vector3d>& r0, const std::vector<Eigen::Vector3d>& d,
                  const Eigen::Vector3d& v, double dt_s, std::vector<Eigen::Vector3d>* a,
                  std::vector<double>* y, std::vector<std::uint8_t>* usable) {
  a->assign(r0.size(), Eigen::Vector3d::Zero());
  y->assign(r0.size(), 0.0);
  usable->assign(r0.size(), 0);
  for (std::size_t i = 0; i < r0.size(); ++i) {
    const Eigen::Vector3d n = r0[i].cross(v);
    const double len = n.norm();
    if (len < 0.05) continue;
    const Eigen::Vector3d nu = n / len;
    (*a)[i] = dt_s * nu.cross(r0[i]);
    (*y)[i] = nu.dot(d[i]);
    (*usable)[i] = 1;
  }
}

/// The translation direction that best explains the derotated flow u_i:
/// u_i lies in the plane of r_i and v, so v minimises sum ((u_i x r_i) . v)^2.
Eigen::Vector3d TranslationDirection(const std::vector<Eigen::Vector3d>& r0,
                                     const std::vector<Eigen::Vector3d>& d, const Eigen::Vector3d& w,
                                     double dt_s, const std::vector<std::uint8_t>& keep) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < r0.size(); ++i) {
    if (!keep[i]) continue;
    const Eigen::Vector3d m = (d[i] - dt_s * r0[i].cross(w)).cross(r0[i]);
    M += m * m.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(M);
  return eig.eigenvectors().col(0);
}

}  // namespace

RotationFit FitRotation(const CameraModel& camera, const PixelFlow& flow, double dt_s,
                        int step_px) {
  if (step_px < 1) throw std::invalid_argument("rotation fit: grid step must be >= 1 px");
  std::vector<Eigen::Vector3d> r0, d;
  for (int row = step_px / 2; row < flow.height(); row += step_px) {
    for (int col = step_px / 2; col < flow.width(); col += step_px) {
      if (!flow.valid.at<std::uint8_t>(row, col)) continue;
      const cv::Vec2f f = flow.flow_px_per_frame.at<cv::Vec2f>(row, col);
      if (!std::isfinite(f[0]) || !std::isfinite(f[1])) continue;
      const Eigen::Vector2d p(col + 0.5, row + 0.5);
      const auto a = camera.PixelToRay(p);
      const auto b = camera.PixelToRay(p + Eigen::Vector2d(f[0], f[1]));
      if (!a || !b) continue;
      r0.push_back(a->normalized());
      d.push_back(b->normalized() - r0.back());
    }
  }
  RotationFit fit;
  if (r0.size() < kMinFitSamples) return fit;
  // Alternate: the rotation given the translation direction (linear), the
  // direction given the rotation (an eigenvector); start from no rotation.
  // Then trim samples more than 3 median residuals off (moving things,
  // flow errors) and alternate again.
  std::vector<std::uint8_t> keep(r0.size(), 1), usable;
  std::vector<Eigen::Vector3d> a;
  std::vector<double> y;
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  for (int round = 0; round < 2; ++round) {
    for (int it = 0; it < kAlternations; ++it) {
      fit.v_dir_C = TranslationDirection(r0, d, w, dt_s, keep);
      EpipolarRows(r0, d, fit.v_dir_C, dt_s, &a, &y, &usable);
      for (std::size_t i = 0; i < keep.size(); ++i) usable[i] = usable[i] && keep[i];
      const RotationFit next = Accumulate(a, y, usable);
      if (!next.ok) return fit;
      const Eigen::Vector3d v = fit.v_dir_C;
      fit = next;
      fit.v_dir_C = v;
      w = fit.w_fit_C;
    }
    if (round == 1) break;
    std::vector<double> res;
    for (std::size_t i = 0; i < r0.size(); ++i) {
      if (usable[i]) res.push_back(std::abs(y[i] - a[i].dot(w)));
    }
    std::nth_element(res.begin(), res.begin() + static_cast<std::ptrdiff_t>(res.size() / 2), res.end());
    const double limit = 3.0 * res[res.size() / 2];
    for (std::size_t i = 0; i < r0.size(); ++i) keep[i] = usable[i] && std::abs(y[i] - a[i].dot(w)) <= limit;
  }
  return fit;
}

}  // namespace wallflow::vision
