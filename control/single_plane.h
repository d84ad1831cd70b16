#pragma once
/// \file
/// One infinite plane on the viewing sphere, in closed form (the paper's Section 5
/// scenario), the single place where the paper's 3D frames are mapped onto the
/// project's, and small analytic scenes (planes, a sinusoidal ground) whose ranges
/// are exact, for tests, q(theta) curves and the stability analysis of
/// docs/paper-3d.md.
///
/// Project conventions (control/frames.h, control/wall_follower_3d.h): integration
/// frame S with the velocity along +x_S; azimuth a anticlockwise about +z_S; the
/// plane's unit normal (vehicle -> plane) n_S = (cos psi sin theta, cos psi cos theta,
/// sin psi), distance d, mu = v / d.
///
/// The paper's frames (Section 5): W_p with the plane in +X, V the velocity frame,
/// R_{W_p V} = R_y(psi_p) R_z(theta_p), gamma_V = (cos a_p cos b, -sin a_p cos b, sin b).
/// With V = S (same axes: x along the velocity, y left, z up) the mapping is
///
///   a = -a_p   (the paper's azimuth is clockwise: note the minus in gamma_V)
///   b = b_p,   theta = theta_p + pi/2,   psi = psi_p,   vector components unchanged,
///
/// because n_V = R_{W_p V}^T e_x = (cos psi_p cos theta_p, -cos psi_p sin theta_p,
/// sin psi_p) = n_S above. So the paper's theta_p = -pi/2 (parallel flight) is the
/// project's theta = 0 (plane on the left, as theta_r = 0 in 2D), and theta_p = 0
/// (straight at the plane) is theta = pi/2. Nothing else in the project uses the
/// paper's angles.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

#include "control/sphere_flow.h"

namespace wallflow::control {

/// Paper (Section 5) -> project angle mapping. See the file comment.
inline double AzimuthFromPaper(double alpha_paper_rad) { return -alpha_paper_rad; }
inline double ThetaFromPaper(double theta_paper_rad) { return theta_paper_rad + kPi / 2; }
inline double PsiFromPaper(double psi_paper_rad) { return psi_paper_rad; }
inline double ThetaToPaper(double theta_rad) { return theta_rad - kPi / 2; }

/// Unit normal (vehicle -> plane) in S for heading theta and tilt psi.
Eigen::Vector3d PlaneNormal_S(double theta_rad, double psi_rad);

/// Exact translational flow of the plane n_S at distance_m for velocity v_S, on
/// every sample of `grid` (rays in S): -(v - (v.g) g) (n.g) / d where n.g > 0, zero
/// (and valid: nothing to see) elsewhere. Throws std::invalid_argument if
/// distance_m <= 0 or n_S is not unit.
SphereFlow PlaneSphereFlow(const SphereGrid& grid, const Eigen::Vector3d& n_S, double distance_m,
                           const Eigen::Vector3d& v_S);

/// Closed forms for the plane (theta, psi) with speed along +x_S, mu = v/d (1/s):
/// kappa(a) in S (docs/paper-3d.md, eq. K).
Eigen::Vector3d SinglePlaneKappa(double alpha_rad, double theta_rad, double psi_rad,
                                 double mu_per_s);
/// lambda_xy(a) = cos psi sin(a + theta) (cos 2a - 2, sin 2a); mu3 = 2 mu / 3.
Eigen::Vector2d SinglePlaneLambdaXY(double alpha_rad, double theta_rad, double psi_rad);
/// q(theta) = 2 pi cos^2 psi sin 2theta + pi cos psi cos psi_r (5 sin(theta_r - theta)
///            - 2 sin(theta + theta_r))   (the continuous integral, eq. Q).
double SinglePlaneQ(double theta_rad, double psi_rad, double theta_ref_rad, double psi_ref_rad);
/// E(theta) = (pi/2)[cos^2 psi (5 + 2 cos 2theta) - 2 cos psi cos psi_r (5 cos(theta -
///            theta_r) + 2 cos(theta + theta_r)) + cos^2 psi_r (5 + 2 cos 2theta_r)].
double SinglePlaneCost(double theta_rad, double psi_rad, double theta_ref_rad,
                       double psi_ref_rad);
/// dq/dtheta; at theta = theta_r, psi = psi_r it is pi cos^2 psi (2 cos 2theta_r - 5) < 0.
double SinglePlaneQSlope(double theta_rad, double psi_rad, double theta_ref_rad,
                         double psi_ref_rad);

/// q(theta) for the single plane through the sampled controller: the exact flow on
/// `grid` (v = 1 m/s, d = 1 m), band quadrature, mu3, the shift identity and the
/// azimuth sum, against the reference (theta_ref, psi_ref). The library function
/// behind `wallflow qcurve --controller 3d`. Throws std::invalid_argument if
/// |psi| >= pi/2 (the plane carries no heading information there), or if
/// `flow_valid` is neither empty (every sample measured) nor of grid.size() (0 marks
/// a sample without flow, e.g. a textureless patch: the usable set of
/// control/wall_follower_3d.h then applies). Returns 0 when no azimuth is usable.
double QForSinglePlane(const SphereGrid& grid, double theta_rad, double psi_rad,
                       double theta_ref_rad, double psi_ref_rad,
                       const std::vector<std::uint8_t>& flow_valid = {});
/// The matching cost E under the same conventions.
double CostForSinglePlane(const SphereGrid& grid, double theta_rad, double psi_rad,
                          double theta_ref_rad, double psi_ref_rad,
                          const std::vector<std::uint8_t>& flow_valid = {});

/// An analytic scene in the world frame W (Z up) whose ranges are exact:
/// half-spaces bounded by planes, and optionally a sinusoidal ground
/// z = z0 + A sin(2 pi x / L) (ridges along y).
struct AnalyticScene3D {
  struct Plane {
    Eigen::Vector3d normal_W;  ///< unit, pointing from free space into the solid
    double offset_m;           ///< plane: normal . x = offset; free space: normal . x < offset
  };
  std::vector<Plane> planes;
  bool sinusoid = false;
  double sinusoid_z0_m = 0, sinusoid_amplitude_m = 0, sinusoid_wavelength_m = 1;

  /// Range (m) along the unit ray_W from p_W to the first surface, +inf if none
  /// within max_range_m. The sinusoid is found by conservative stepping (the surface's
  /// slope bounds how fast the ray can approach it) to 1e-9 m.
  double Range(const Eigen::Vector3d& p_W, const Eigen::Vector3d& ray_W,
               double max_range_m = 1e4) const;
  /// Smallest distance from p_W to a plane, and the height above the sinusoid (a
  /// vertical, not Euclidean, clearance); negative inside a solid.
  double Clearance(const Eigen::Vector3d& p_W) const;
  /// Height of the sinusoidal ground at x (m).
  double GroundHeight(double x_m) const;
};

/// Ideal sphere sensor on an analytic scene: for every sample of `grid` (rays in S,
/// S placed in W by R_WS at p_W), the exact translational flow -(v - (v.g) g) / r in S
/// for the body velocity v_S; rays that meet nothing give zero flow, marked valid.
SphereFlow SampleSphereFlow(const SphereGrid& grid, const Eigen::Matrix3d& R_WS,
                            const Eigen::Vector3d& p_W, const Eigen::Vector3d& v_S,
                            const AnalyticScene3D& scene);

}  // namespace wallflow::control
