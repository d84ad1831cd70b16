#pragma once
/// \file
/// `wallflow qcurve --controller 3d` as a library: q(theta) of the paper's Section 5
/// controller for the single infinite plane (control/single_plane.h QForSinglePlane:
/// exact flow on a sphere grid, band quadrature, mu3, shift identity), its equilibria,
/// their stability, the basin of theta_r, and the files that show them.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "apps/io/outputs.h"
#include "control/qcurve.h"

namespace wallflow::loop {

struct QCurve3DConfig {
  double theta_ref_rad = 0.0;  ///< --theta-r: 0 = plane on the left, pi/2 = straight at it
  double psi_rad = 0.0;        ///< --psi: tilt of the plane's normal, |psi| < pi/2
  /// --psi-r: tilt of the reference pattern; empty = psi (the controller's default
  /// PsiReference::kFitted, exact for one plane).
  std::optional<double> psi_ref_rad;
  std::size_t n_azimuth = 64, n_elevation = 32;  ///< --sphere-grid AxE
  std::size_t points = 720;                      ///< theta_j = 2 pi j / points
  /// --wall-band: each band is integrated over |b| < this (control/wall_follower_3d.h
  /// WallFollower3DParams::band_half_width_rad, docs/paper-3d.md Section 7b), in
  /// (0, pi/2]; pi/2 (the default here) is the paper's full band.
  double wall_band_rad = 1.5707963267948966;
};

struct QCurve3DResult {
  std::vector<double> theta_rad, q;
  std::vector<control::Equilibrium> equilibria;
  std::optional<control::Basin> basin;
  std::string basin_note;         ///< Why there is no basin, when there is none.
  double slope_at_theta_r = 0.0;  ///< dq/dtheta at theta_r (central difference)
  double psi_ref_rad = 0.0;       ///< the reference tilt used
  double band_edge_rad = 0.0;     ///< the window's edge on the grid (BandEdgeRad)
  double band_m = 2.0;            ///< the window's shape m (BandShape; 2 on the full band)
};

/// Throws std::invalid_argument (naming the option) for |psi| or |psi_r| >= pi/2, a
/// bad grid or point count, or a --wall-band outside (0, pi/2] or keeping fewer than
/// two elevations per side.
QCurve3DResult ComputeQCurve3D(const QCurve3DConfig& config);

/// qcurve.csv (theta_rad,q), qcurve.png, summary.json into `out`.
void WriteQCurve3DOutputs(const QCurve3DConfig& config, const QCurve3DResult& result,
                          const OutputDir& out);

}  // namespace wallflow::loop
