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
};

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

/// The ideal sphere sensor in B and P for these options (grid, noise): one cast of
/// both grids' rays per step when both are wanted. Holds a reference to the scene.
std::unique_ptr<SphereFlowSensor3D> MakeIdealSphereFlowSensor3D(const render::Scene& scene,
                                                                const ClosedLoop3DOptions& options);

/// The 3D loop, as a library, in the shape of the 2D one (ClosedLoop2D): valid once
/// constructed, advanced by Step(). Sample k is taken at t = k dt: the clearance and
/// altitude at the pose, the sensor's measurement of the motion into it (body rate
/// from the previous pose), the commands; then the vehicle moves on, the commands
/// held over the step. The run is done after sample round(duration / dt), or at the
/// first collision with stop_on_collision. Deterministic: the noise is drawn from
/// std::mt19937_64(seed). Holds references to the scene and the sensor; move-only.
class ClosedLoop3D {
 public:
  /// On the ideal sphere sensor (MakeIdealSphereFlowSensor3D), owned by the loop.
  /// Throws std::invalid_argument on bad options (naming the option).
  ClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
               const ClosedLoop3DOptions& options);
  /// On any sensor (its grid must be options.n_azimuth x n_elevation; options' noise
  /// fields are the ideal sensor's and are not used here). stage_times() counts the
  /// sensor's stages from here on.
  ClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D& sensor,
               const control::Vehicle3DState& start, const ClosedLoop3DOptions& options);
  ClosedLoop3D(ClosedLoop3D&&) noexcept;
  ~ClosedLoop3D();

  /// Takes the next sample and advances the vehicle. Precondition: !done().
  ClosedLoop3DSample Step();

  bool done() const { return done_; }
  const ClosedLoop3DOptions& options() const { return options_; }
  long steps_total() const { return steps_; }  ///< round(duration / dt): samples - 1.
  long samples_done() const { return k_; }
  std::size_t collisions() const { return collisions_; }  ///< Samples in collision.
  /// Over the samples so far (+inf and NaN before the first).
  double min_clearance_m() const { return min_clearance_m_; }
  double mean_clearance_m() const;
  /// The sensor's stages and the control stage since construction (ms).
  StageTimes stage_times() const;

 private:
  /// sensor null: the ideal one, owned.
  ClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D* sensor,
               const control::Vehicle3DState& start, const ClosedLoop3DOptions& options);

  const render::Scene* scene_;
  ClosedLoop3DOptions options_;  // validated first: the members below rely on it
  std::unique_ptr<SphereFlowSensor3D> owned_sensor_;
  SphereFlowSensor3D* sensor_;
  control::SphereGrid grid_;
  control::Vehicle3D vehicle_;
  control::WallFollower3D wall_;
  control::TerrainFollower terrain_;
  std::mt19937_64 rng_;
  StageTimes times_before_;
  double control_ms_ = 0.0;
  control::Vehicle3DState state_;
  Eigen::Matrix3d R_WB_prev_;
  long steps_ = 0, k_ = 0;
  bool done_ = false;
  std::size_t collisions_ = 0;
  double min_clearance_m_ = 0.0, sum_clearance_m_ = 0.0;
};

struct ClosedLoop3DResult {
  std::vector<ClosedLoop3DSample> samples;  ///< one per step, t = 0 included
  std::size_t collisions = 0;               ///< steps that ended in collision
  double min_clearance_m = 0, mean_clearance_m = 0;
  StageTimes stage_times;  ///< the sensor's stages and the control stage (ms)
};

/// Runs a ClosedLoop3D on the ideal sphere sensor until done, keeping every sample.
ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& options);

/// The same on any sensor (the second ClosedLoop3D constructor).
ClosedLoop3DResult RunClosedLoop3D(const render::Scene& scene, SphereFlowSensor3D& sensor,
                                   const control::Vehicle3DState& start,
                                   const ClosedLoop3DOptions& options);

}  // namespace wallflow::loop
