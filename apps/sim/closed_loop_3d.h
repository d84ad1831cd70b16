#pragma once
/// \file
/// The 3D closed loop on a world: a sphere flow sensor (SphereFlowSensor3D: the
/// ideal one of render/ideal_sphere_sensor.h, or the rendered one of
/// apps/sim/rendered_sphere_sensor.h) in the body frame B and in the pitch frame P,
/// the wall follower (yaw) and the terrain follower (pitch) of
/// control/terrain_follower.h, and the 3D vehicle of control/vehicle_3d.h. A
/// library, so tests and the `sim` command drive it without a process. See
/// docs/paper-3d.md.

#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "apps/sim/closed_loop.h"

#include "control/terrain_follower.h"
#include "control/vehicle_3d.h"
#include "control/wall_follower_3d.h"
#include "render/scene.h"

namespace wallflow::loop {

using vision::SphereFlowSensor3D;
using vision::SphereSensorInput3D;

/// The constant body rate that turns R_WB0 into R_WB1 over dt_s > 0: log(R_B0B1) / dt.
Eigen::Vector3d BodyRateBetween(const Eigen::Matrix3d& R_WB0, const Eigen::Matrix3d& R_WB1,
                                double dt_s);

struct ClosedLoop3DOptions {
  double speed_m_per_s = 1.0;
  double dt_s = 0.02;
  double duration_s = 60.0;
  std::size_t n_azimuth = 64, n_elevation = 32;
  bool steer_yaw = true;    ///< wall follower in B -> yaw rate
  bool steer_pitch = true;  ///< terrain follower in P -> pitch rate
  control::WallFollower3DParams wall;
  control::TerrainFollowerParams terrain;
  /// Pitch-rate commands are saturated to keep |pitch| within this bound, (0, pi/2].
  double max_abs_pitch_rad = 0.7853981633974483;
  double noise_sigma_rad_per_s = 0.0;  ///< per flow component, >= 0
  double noise_rel = 0.0;              ///< fraction of the mean |flow|, >= 0
  unsigned long long seed = 1;
  double collision_radius_m = 0.05;    ///< clearance at or below this is a collision, > 0
  bool stop_on_collision = true;
  /// false: ClosedLoop3DResult::samples keeps only the latest sample (long runs that
  /// stream every sample through the observer instead of holding them all).
  bool record_samples = true;
};

struct ClosedLoop3DSample;
/// Called with every sample as it is recorded (k = step index, 0 at t = 0); returning
/// false ends the run after that sample (the `sim` command's Ctrl-C and progress bar).
using ClosedLoop3DObserver = std::function<bool(const ClosedLoop3DSample&, long k)>;

struct ClosedLoop3DSample {
  double t_s = 0;
  control::Vehicle3DState state;
  control::Vehicle3DInput input;
  double clearance_m = 0;  ///< distance to the nearest surface (render::Scene::Clearance)
  double altitude_m = 0;   ///< range straight down (world -Z), +inf over nothing
  control::Command3D wall, terrain;
  /// Of the grid the wall law used (B), and of the terrain law's (P): valid samples.
  double valid_fraction_B = 0, valid_fraction_P = 0;
};

struct ClosedLoop3DResult {
  std::vector<ClosedLoop3DSample> samples;  ///< one per step, t = 0 included
  std::size_t collisions = 0;               ///< steps that ended in collision
  double min_clearance_m = 0, mean_clearance_m = 0;
  StageTimes stage_times;  ///< the sensor's stages and the control stage (ms)
};

/// The ideal sphere sensor in B and P for these options (grid, noise): one cast of
/// both grids' rays per step when both are wanted. Holds a reference to the scene.
std::unique_ptr<SphereFlowSensor3D> MakeIdealSphereFlowSensor3D(const render::Scene& scene,
                                                                const ClosedLoop3DOptions& options);

/// Flies from `start` for options.duration_s (commands held over each step) on the
/// ideal sphere sensor (MakeIdealSphereFlowSensor3D). The noise is drawn from
/// std::mt19937_64(seed): a run is a function of its inputs. Throws
/// std::invalid_argument on bad options (naming the option).
ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& options,
                                   const ClosedLoop3DObserver& observer = {});

/// The same loop on any sensor (its grid must be options.n_azimuth x n_elevation;
/// options' noise fields are the ideal sensor's and are not used here). The
/// sensor's stage times accumulate over the run.
ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D& sensor,
                                   const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& options,
                                   const ClosedLoop3DObserver& observer = {});

}  // namespace wallflow::loop
