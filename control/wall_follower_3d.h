#pragma once
/// \file
/// The paper's 3D wide-field wall follower (Section 5; EQUATIONS.md, 3D section),
/// written in the project's conventions (control/frames.h). The derivation, the
/// one mapping from the paper's frames and the handling of missing samples are in
/// docs/paper-3d.md.
///
/// Integration frame S: the controller integrates flow sampled on a SphereGrid whose
/// azimuth runs anticlockwise about +z_S from +x_S and whose elevation is measured
/// from the (x_S, y_S) plane. The vehicle's velocity must lie along +x_S. For wall
/// following S = B (FLU body): the "heading" theta is yaw about +z_B. For terrain
/// following (control/terrain_follower.h) S = P, a frame about the body's pitch axis.
///
/// Single plane, in the project's conventions: the unit normal from the vehicle to
/// the plane is, in S,
///
///   n_S = (cos psi sin theta, cos psi cos theta, sin psi),   distance d, mu = v / d
///
/// so theta = 0, psi = 0 flies parallel to a plane on the left (as theta_r = 0 in 2D),
/// theta = pi/2 flies straight at it, theta = pi parallel with it on the right, and
/// psi tilts its normal out of the (x_S, y_S) plane. Then (docs/paper-3d.md)
///
///   kappa(a)   = int_{-pi/2}^{pi/2} [phi(a, b) - phi(a + pi, -b)] db
///              = (2 mu / 3) (cos psi sin(a + theta) (cos 2a - 2),
///                            cos psi sin(a + theta) sin 2a,
///                            sin psi cos a)                          (in S)
///   mu3        = 2 mu / 3,    lambda_xy = kappa_xy / mu3
///   d lambda_xy / d theta (a) = diag((2 - cos 2a)/(2 + cos 2a), -1) lambda_xy(a + pi/2)
///   q          = -int (lambda_xy(a) - lambda_ref(a)) . d lambda_xy/d theta (a) da
///   E          = 1/2 int |lambda_xy(a) - lambda_ref(a)|^2 da,     q = -dE/dtheta
///
/// with lambda_ref(a) = cos psi_r sin(a + theta_r) (cos 2a - 2, sin 2a).

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "control/sphere_flow.h"

namespace wallflow::control {

/// Weights W_j (radians) of the elevation-band quadrature int_{-pi/2}^{pi/2} f(b) db
/// on the grid's elevations: Fejer's first rule in x = sin b (its nodes are exactly
/// the half-step elevations), divided by cos b_j. Exact for every integrand of the
/// form cos b * P(sin b) with P a polynomial of degree < n_elevation, which includes
/// the band integrand of any single plane (degree 2). All weights are positive.
std::vector<double> BandQuadratureWeights(const SphereGrid& grid);

/// The elevation window of a band: integrate over |b| <= BandEdge(grid, half_width),
/// the cell edge just outside the outermost elevation with |b_j| < half_width_rad (pi/2
/// for the full band). Throws std::invalid_argument unless half_width_rad is in
/// (0, pi/2] and at least two elevations per side fall inside.
double BandEdgeRad(const SphereGrid& grid, double half_width_rad);

/// Weights W_j (radians) of the windowed band quadrature int_{-B}^{B} f(b) db,
/// B = BandEdgeRad(grid, half_width_rad): zero outside the window; inside, Fejer's
/// first-rule weights (in x = sin b) minimally corrected (least-norm) so that the rule
/// is exact for cos b * P(sin b), deg P <= 3, on [-B, B]; then divided by cos b_j.
/// half_width_rad >= pi/2 gives BandQuadratureWeights(grid) exactly.
std::vector<double> BandQuadratureWeights(const SphereGrid& grid, double half_width_rad);

/// The single plane's band integral over the window |b| <= B (X = sin B), in the form
/// kappa = mu (cos psi sin(a + theta) s3 (cos 2a - m), cos psi sin(a + theta) s3 sin 2a,
/// sin psi j cos a), docs/paper-3d.md Section 7b. Full band: s3 = j = 2/3, m = 2.
struct BandShape {
  double s3 = 2.0 / 3.0;  ///< X - X^3/3 = (1/2) int cos^3 b db (rad)
  double j = 2.0 / 3.0;   ///< 2 X^3 / 3 = int sin^2 b cos b db (rad)
  double m = 2.0;         ///< 2 / (1 - X^2/3) - 1 = 2 int cos b / int cos^3 b - 1 (> 1)
};
/// The shape of the window |b| <= edge_rad (edge in (0, pi/2]).
BandShape BandShapeForEdge(double edge_rad);

/// Per-azimuth result of the band integration (kappa) and its normalisation.
struct SphereKappa {
  std::vector<Eigen::Vector3d> kappa_S;  ///< kappa(alpha_i), rad/s * rad, components in S
  /// usable[i] = 1 where the whole elevation band of alpha_i and of alpha_i + pi/2
  /// (and so of their antipodes) is valid. Invariant under quarter turns.
  std::vector<std::uint8_t> usable;
  std::size_t usable_count = 0;
  /// Least-squares single-plane fit over the usable azimuths:
  /// kappa_y ~ a1 sin a sin 2a + a2 cos a sin 2a, kappa_z ~ c cos a. For one plane
  /// a1 = mu3 cos psi cos theta, a2 = mu3 cos psi sin theta, c = mu3 sin psi.
  double fit_a1 = 0, fit_a2 = 0, fit_c = 0;
  /// mu3 (1/s): the paper's Fourier formula when every azimuth is usable, the fit
  /// amplitude sqrt(a1^2 + a2^2 + c^2) otherwise (equal for a single plane).
  double mu3_per_s = 0;
  double theta_fit_rad = 0;  ///< atan2(a2, a1): heading of the fitted plane
  /// atan2(c / j, hypot(a1, a2) / s3): tilt of the fitted plane (full band: c / hypot).
  double psi_fit_rad = 0;
  /// The window's shape. For one plane mu3 = s3 mu, so lambda_xy = kappa_xy / mu3 is
  /// cos psi sin(a + theta) (cos 2a - m, sin 2a) and the plane's mu = mu3 / s3.
  BandShape shape;
};

/// Band integration (kappa), usable set and mu3 of `flow` (grid and vectors in S).
/// `weights` from BandQuadratureWeights(flow.grid); elevations of weight 0 are outside
/// the window and need no valid flow. Throws std::invalid_argument on mismatched sizes
/// or a non-finite valid sample.
SphereKappa ComputeKappa(const SphereFlow& flow, const std::vector<double>& weights);
/// The same on the window |b| <= band_edge_rad: weights from
/// BandQuadratureWeights(grid, half_width) and band_edge_rad = BandEdgeRad(grid,
/// half_width).
SphereKappa ComputeKappa(const SphereFlow& flow, const std::vector<double>& weights,
                         double band_edge_rad);

/// lambda_ref(a) = cos psi_r sin(a + theta_r) (cos 2a - m, sin 2a): the single-plane
/// pattern at the desired heading and tilt (m = 2: the full band).
Eigen::Vector2d ReferenceLambdaXY(double alpha_rad, double theta_ref_rad, double psi_ref_rad,
                                  double m = 2.0);

/// The diagonal of the shift identity at azimuth alpha:
/// ((m - cos 2a) / (m + cos 2a), -1). m > 1, so (m + cos 2a) >= m - 1 > 0: bounded.
Eigen::Vector2d ShiftIdentityDiagonal(double alpha_rad, double m = 2.0);

/// E and q against one reference.
struct CostAndQ3D {
  double cost = 0;  ///< E over the usable azimuths (rad)
  double q = 0;     ///< -dE/dtheta (rad per rad; the paper's theta_dot = q)
};

/// E and q for measured kappa against (theta_ref, psi_ref), sums over the usable
/// azimuths times the azimuth step. mu3 must be > 0.
CostAndQ3D EvaluateReference3D(const SphereGrid& grid, const SphereKappa& kappa,
                               double theta_ref_rad, double psi_ref_rad);

/// Which side of the integration frame the plane is tracked on: theta_r base 0
/// (plane towards +y_S), pi (towards -y_S), or the paper's Section 4 switching (the
/// smaller E, ties to 0).
enum class PlaneSide { kLeft, kRight, kAuto };

/// Where psi_r comes from. kFixed: params.psi_ref_rad (the paper's lambda(a; theta_r,
/// psi_r) with a given psi_r). kFitted: the tilt of the fitted plane, psi_fit_rad
/// (beyond the paper; makes theta_r an equilibrium for every tilt, docs/paper-3d.md).
enum class PsiReference { kFixed, kFitted };

/// Which scale the distance regulation compares with mu_ref.
/// kInPlane: mu_xy = hypot(a1, a2) / s3 (1.5 hypot on the full band), the part of the
///   flow that lambda_xy is made of. For one plane it is v cos(psi) / d (the distance
///   d along the normal; d / cos psi along the normal's projection on (x_S, y_S)):
///   1.0/s at 1 m for the level ground in P. Where a wall and the ground are seen
///   along a ray pair by different rays, their band integrals add (a virtual plane with
///   normal n_w / d_w + n_g / h), and mu_xy is the in-plane plane's v / d alone: the
///   wall's in B, the ground's in P. Rays that see both (the wall hides the floor
///   beyond it) give max instead of the sum: 1 m from an infinite wall and the floor
///   (the canyon's start) the ideal in-plane rate in P is 0.67/s on the full band, not
///   1.0/s (0.81/s with a 30 deg window; 0.69/s in the built-in canyon), the deficit
///   computed by quadrature in docs/paper-3d.md Section 7b (test
///   TerrainFollower.InPlaneRateInTheCanyonCornerIsTheOcclusionDeficit).
/// kTotal: mu = 1.5 mu3, the paper's normalisation (v / d for one plane, any psi).
enum class DistanceMeasure { kInPlane, kTotal };

/// Parameters of WallFollower3D. Angles in radians.
struct WallFollower3DParams {
  PlaneSide side = PlaneSide::kAuto;
  PsiReference psi_reference = PsiReference::kFitted;
  double psi_ref_rad = 0.0;  ///< used with kFixed, |psi_ref| < pi/2
  /// theta_r = atan(k (mu_r - m)) on the left, pi - atan(k (mu_r - m)) on the right,
  /// with m chosen by distance_measure; false: theta_r = 0 or pi.
  bool distance_control = true;
  DistanceMeasure distance_measure = DistanceMeasure::kInPlane;
  double mu_ref_per_s = 1.0;   ///< v_nominal / d_desired, > 0
  double gain_k_s = 1.0;       ///< k, seconds, > 0
  double steering_gain_per_s = 1.0;  ///< rate command = gain * q, > 0
  double max_rate_rad_per_s = std::numeric_limits<double>::infinity();  ///< > 0
  double min_mu_per_s = 1e-9;  ///< at or below: no command (flow_available = false)
  /// Fewer usable azimuths than this fraction: no command. In (0, 1].
  double min_usable_fraction = 0.125;
  /// Each band is integrated over |b| < this (BandEdgeRad), in (0, pi/2]; pi/2: the
  /// paper's full band. A narrower window keeps the poles of S out of kappa (in P the
  /// walls, docs/paper-3d.md Section 7b); the law is re-derived for it (BandShape).
  double band_half_width_rad = 1.5707963267948966;
};

/// One update.
struct Command3D {
  double rate_rad_per_s = 0;  ///< clamp(gain * q): rate of theta (about +z_S)
  double q = 0;               ///< -dE/dtheta at the chosen reference
  double mu_per_s = 0;        ///< mu3 / s3 (1.5 mu3 on the full band): the single plane's v / d
  double mu3_per_s = 0;
  double mu_in_plane_per_s = 0;  ///< hypot(a1, a2) / s3 (see DistanceMeasure)
  double theta_ref_rad = 0;   ///< in [0, 2 pi)
  double psi_ref_rad = 0;
  double cost = 0;            ///< E at the chosen reference
  double usable_fraction = 0;
  double theta_fit_rad = 0;   ///< diagnostics from the fit (not used for steering)
  double psi_fit_rad = 0;
  bool flow_available = false;
  PlaneSide side = PlaneSide::kLeft;  ///< kLeft or kRight
};

/// The Section 5 controller on a sphere grid. Weights and per-azimuth tables are
/// precomputed for one grid; Update is then a pure function of the flow.
class WallFollower3D {
 public:
  /// Throws std::invalid_argument naming the first bad parameter and its value.
  WallFollower3D(const SphereGrid& grid, const WallFollower3DParams& params);
  /// flow: grid equal to the constructor's, vectors in S. Throws std::invalid_argument
  /// on another grid, mismatched sizes or a non-finite valid sample.
  Command3D Update(const SphereFlow& flow) const;
  const WallFollower3DParams& params() const { return params_; }
  const SphereGrid& grid() const { return grid_; }
  const std::vector<double>& band_weights() const { return weights_; }

 private:
  SphereGrid grid_;
  WallFollower3DParams params_;
  std::vector<double> weights_;
  double band_edge_rad_;
};

}  // namespace wallflow::control
