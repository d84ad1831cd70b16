#pragma once
/// \file
/// Terrain following, beyond the paper: the Section 5 construction about the body's
/// pitch axis, with the ground as the plane, steers pitch; combined with the paper's
/// wall follower (about the yaw axis) it follows a wall and the terrain below at once.
/// Derivation in docs/paper-3d.md ("Terrain following").
///
/// Pitch integration frame P, fixed in the body B (FLU):
///
///   x_P = x_B (the velocity),   y_P = -z_B (down),   z_P = y_B (the pitch axis)
///
/// The azimuth of P runs about y_B through forward, down, back and up; P's elevation
/// leans towards the left. Flat ground below a level body is then the single plane of
/// control/single_plane.h at theta_P = 0, psi_P = 0 ("on the left" of P), a body
/// pitched nose-up by g sees it at theta_P = -g, and a bank tilts it by psi_P. The
/// heading theta_P grows with nose-down rotation about +y_B = +z_P, so the pitch-rate
/// command (nose up positive) is minus the P-frame rate.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "control/single_plane.h"
#include "control/sphere_flow.h"
#include "control/vehicle_3d.h"
#include "control/wall_follower_3d.h"

namespace wallflow::control {

/// R_BP: P's axes as columns in B (see the file comment).
Eigen::Matrix3d PitchFrame_R_BP();

/// Resamples flow sampled on a grid in frame A onto `grid_S` in frame S (R_AS places S
/// in A): bilinear in (azimuth, elevation) on A's grid (wrapping in azimuth, clamped
/// at the poles), projected onto the sphere's tangent plane at the target ray and
/// rotated into S. A target is valid only where its four neighbours are. Use it to
/// feed TerrainFollower from a B-frame SphereFlow: ResampleSphereFlow(flow_B,
/// PitchFrame_R_BP(), grid). Throws std::invalid_argument on mismatched sizes.
SphereFlow ResampleSphereFlow(const SphereFlow& flow_A, const Eigen::Matrix3d& R_AS,
                              const SphereGrid& grid_S);

/// The same resampling with its map (neighbours and weights of every target sample)
/// computed once, for a fixed source grid, rotation and target grid.
class SphereResampler {
 public:
  SphereResampler(const SphereGrid& grid_A, const Eigen::Matrix3d& R_AS, const SphereGrid& grid_S);
  /// Throws std::invalid_argument if flow_A's grid is not the constructor's grid_A.
  SphereFlow Resample(const SphereFlow& flow_A) const;

 private:
  SphereGrid grid_A_, grid_S_;
  Eigen::Matrix3d R_AS_;
  std::vector<std::size_t> index_;  ///< 4 per target sample
  std::vector<double> weight_;      ///< 4 per target sample, zero weights skipped
};

/// Parameters: the plane construction's (side is forced to kLeft: ground below),
/// mu_ref = v_nominal / h_desired.
struct TerrainFollowerParams {
  WallFollower3DParams plane;
};

/// Pitch command from P-frame flow.
struct TerrainCommand {
  double pitch_rate_rad_per_s = 0;  ///< nose up positive: -plane.rate_rad_per_s
  Command3D plane;                  ///< the construction in P (theta_P, mu = v / h, ...)
};

class TerrainFollower {
 public:
  /// grid_P: the grid the P-frame flow is sampled on. Throws std::invalid_argument on
  /// bad parameters.
  TerrainFollower(const SphereGrid& grid_P, const TerrainFollowerParams& params);
  /// flow_P: rays and vectors in P. Throws as WallFollower3D::Update.
  TerrainCommand Update(const SphereFlow& flow_P) const;

 private:
  WallFollower3D follower_;
};

/// Both commands at once, for the vehicle of control/vehicle_3d.h: yaw rate from the
/// wall follower in B, pitch rate from the terrain follower in P. Where the wall and
/// the ground are not both visible along a ray pair, their band-integrated flows add,
/// and the ground's part in B lies in kappa_z, which does not enter lambda_xy (the
/// wall's part in P likewise): the two laws are decoupled up to the rays that see
/// both, which docs/paper-3d.md measures in closed loop.
struct WallTerrainCommand {
  double yaw_rate_rad_per_s = 0;
  double pitch_rate_rad_per_s = 0;
  Command3D wall;
  TerrainCommand terrain;
};

class WallTerrainFollower {
 public:
  WallTerrainFollower(const SphereGrid& grid_B, const WallFollower3DParams& wall,
                      const SphereGrid& grid_P, const TerrainFollowerParams& terrain);
  WallTerrainCommand Update(const SphereFlow& flow_B, const SphereFlow& flow_P) const;

 private:
  WallFollower3D wall_;
  TerrainFollower terrain_;
};

/// Closed loop on an analytic scene with the ideal sphere sensor (exact flow from
/// exact ranges, control/single_plane.h): the tool of the tests and of the stability
/// analysis in docs/paper-3d.md.
struct FlightOptions3D {
  double speed_m_per_s = 1.0;
  double dt_s = 0.02;
  double duration_s = 20.0;
  std::size_t n_azimuth = 64, n_elevation = 32;
  bool steer_yaw = true;     ///< wall follower in B -> yaw rate
  bool steer_pitch = false;  ///< terrain follower in P -> pitch rate
  /// The pitch-rate command is saturated so that |pitch| stays within this bound (a
  /// fixed-wing's envelope; without it the pitch law can climb onto a wall and follow
  /// it vertically, docs/paper-3d.md). In (0, pi/2].
  double max_abs_pitch_rad = 0.7853981633974483;
  WallFollower3DParams wall;
  TerrainFollowerParams terrain;
  /// Gaussian noise added to every flow vector (each component, then projected onto
  /// the tangent plane), rad/s; 0 = exact flow. Drawn from std::mt19937_64(seed).
  double flow_noise_rad_per_s = 0.0;
  unsigned long long seed = 1;
};

struct FlightSample3D {
  double t_s = 0;
  Vehicle3DState state;
  Vehicle3DInput input;
  double clearance_m = 0;  ///< AnalyticScene3D::Clearance at the state
  Command3D wall, terrain;
};

struct FlightLog3D {
  std::vector<FlightSample3D> samples;  ///< one per step, including t = 0
  bool collided = false;                ///< stopped at the first clearance <= 0
};

/// Flies the vehicle of control/vehicle_3d.h from `start` for options.duration_s,
/// commands held over each step. Throws std::invalid_argument on bad options.
FlightLog3D FlyAnalytic(const AnalyticScene3D& scene, const Vehicle3DState& start,
                        const FlightOptions3D& options);

}  // namespace wallflow::control
