#include "apps/run/qcurve3d_run.h"

#include <cmath>
#include <fmt/format.h>
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "apps/io/plots.h"
#include "apps/io/parse.h"
#include "apps/run/qcurve_run.h"
#include "control/frames.h"
#include "control/single_plane.h"
#include "control/sphere_flow.h"
#include "control/wall_follower_3d.h"

namespace wallflow::loop {

QCurve3DResult ComputeQCurve3D(const QCurve3DConfig& c) {
  if (!(std::abs(c.psi_rad) < kPi / 2)) {
    throw std::invalid_argument(
        fmt::format("--psi: |psi| must be < pi/2 rad (a plane edge-on to the yaw plane carries "
                    "no heading), got {}",
                    c.psi_rad));
  }
  if (c.psi_ref_rad && !(std::abs(*c.psi_ref_rad) < kPi / 2)) {
    throw std::invalid_argument(
        fmt::format("--psi-r: |psi_r| must be < pi/2 rad, got {}", *c.psi_ref_rad));
  }
  if (!std::isfinite(c.theta_ref_rad)) {
    throw std::invalid_argument(fmt::format("--theta-r: not finite: {}", c.theta_ref_rad));
  }
  CheckSphereGrid(c.n_azimuth, c.n_elevation);
  if (c.points < 8 || c.points > 1000000) {
    throw std::invalid_argument(fmt::format("--points: must be in [8, 1e6], got {}", c.points));
  }
  const control::SphereGrid grid(c.n_azimuth, c.n_elevation);
  QCurve3DResult r;
  r.psi_ref_rad = c.psi_ref_rad.value_or(c.psi_rad);
  std::vector<double> weights;
  try {
    r.band_edge_rad = control::BandEdgeRad(grid, c.wall_band_rad);
    weights = control::BandQuadratureWeights(grid, c.wall_band_rad);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("--wall-band: {} (grid {}x{})", e.what(),
                                            c.n_azimuth, c.n_elevation));
  }
  r.band_m = control::BandShapeForEdge(r.band_edge_rad).m;
  // The sampled controller's q for the plane at theta (v = 1 m/s, d = 1 m): exact flow
  // on the grid, the windowed band quadrature, mu3, the shift identity, the azimuth
  // sum. On the full band (weights and shape exact) this is QForSinglePlane bit for bit.
  const std::function<double(double)> q = [&](double theta) {
    const control::SphereFlow f = control::PlaneSphereFlow(
        grid, control::PlaneNormal_S(theta, c.psi_rad), 1.0, Eigen::Vector3d::UnitX());
    const control::SphereKappa k = control::ComputeKappa(f, weights, r.band_edge_rad);
    if (!(k.mu3_per_s > 0)) return 0.0;
    return control::EvaluateReference3D(grid, k, c.theta_ref_rad, r.psi_ref_rad).q;
  };
  for (std::size_t j = 0; j < c.points; ++j) {
    const double th = kTwoPi * static_cast<double>(j) / static_cast<double>(c.points);
    r.theta_rad.push_back(th);
    r.q.push_back(q(th));
  }
  r.equilibria = control::FindEquilibria(q, 1440);
  // Central difference; q is a trigonometric polynomial in theta on a fixed grid, so
  // h = 1e-5 rad leaves ~1e-10 truncation and rounding error.
  constexpr double kH = 1e-5;
  r.slope_at_theta_r = (q(c.theta_ref_rad + kH) - q(c.theta_ref_rad - kH)) / (2 * kH);
  try {
    r.basin = control::BasinOfAttraction(r.equilibria, WrapTwoPi(c.theta_ref_rad));
  } catch (const std::invalid_argument& e) {
    r.basin_note = e.what();
  }
  return r;
}

void WriteQCurve3DOutputs(const QCurve3DConfig& c, const QCurve3DResult& r, const OutputDir& out) {
  WriteFileAtomic(out.Path("qcurve.csv"), QCurveCsv(r.theta_rad, r.q));
  std::vector<CurveMark> marks;
  for (const auto& e : r.equilibria) marks.push_back({e.theta_rad, e.stable});
  const std::string title = fmt::format(
      "q(theta), single plane (3d), theta_r = {:.4f} pi, psi = {:.1f} deg, psi_r = {:.1f} deg, "
      "{}x{}, band {:.1f} deg",
      c.theta_ref_rad / kPi, c.psi_rad * 180 / kPi, r.psi_ref_rad * 180 / kPi, c.n_azimuth,
      c.n_elevation, r.band_edge_rad * 180 / kPi);
  WriteFileAtomic(out.Path("qcurve.png"),
                  EncodePng(DrawQCurve(r.theta_rad, {r.q}, {"sphere grid"}, marks,
                                       c.theta_ref_rad, title)));
  nlohmann::ordered_json j;
  j["controller"] = "3d";
  j["theta_r_rad"] = c.theta_ref_rad;
  j["psi_rad"] = c.psi_rad;
  j["psi_r_rad"] = r.psi_ref_rad;
  j["sphere_grid"] = {c.n_azimuth, c.n_elevation};
  j["points"] = c.points;
  j["wall_band_rad"] = c.wall_band_rad;
  j["band_edge_rad"] = r.band_edge_rad;
  j["band_m"] = r.band_m;
  j["slope_at_theta_r"] = r.slope_at_theta_r;
  AddEquilibriaJson(r.equilibria, r.basin, r.basin_note, j);
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
}

}  // namespace wallflow::loop
