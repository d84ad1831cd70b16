#pragma once
/// \file
/// `wallflow sim --controller 3d` as a library: load a world, fly the 3D closed loop
/// of apps/sim/closed_loop_3d.h (3D vehicle, ideal or rendered sphere sensor, wall follower on
/// yaw and/or terrain follower on pitch) and write trajectory.csv, summary.json and
/// map.png (top view beside a side view) atomically into an output folder.

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "apps/sim/closed_loop_3d.h"
#include "apps/run/sim_run.h"
#include "worlds/world.h"

namespace wallflow::loop {

/// Which laws steer: the wall follower (yaw), the terrain follower (pitch), or both.
enum class Laws3D { kAuto, kWall, kTerrain, kBoth };
/// "auto" | "wall" | "terrain" | "both"; throws std::invalid_argument naming `option`.
Laws3D ParseLaws3D(const std::string& text, const std::string& option);
const char* Laws3DName(Laws3D laws);
/// kAuto resolved per world: canyon -> both; other 3D worlds (World::is_3d: terrain,
/// plane, 3D scene files) -> terrain; 2D worlds -> wall. Others are returned as given.
Laws3D ResolveLaws3D(Laws3D laws, const worlds::World& world);

/// The settings of a 3D run, SI units (the CLI's option names in comments).
struct Sim3DConfig {
  std::string world = "canyon";         ///< --world: built-in name or file
  std::size_t max_triangles = 0;        ///< --max-triangles; 0: kMaxWorldTriangles
  /// --start X,Y,Z,YAW[,PITCH] (m, rad); empty: the world's start pose, pitch 0.
  std::optional<Eigen::Vector3d> start_p_W;
  double start_yaw_rad = 0, start_pitch_rad = 0;
  double duration_s = 60;               ///< --duration, > 0
  unsigned long long seed = 1;          ///< --seed (flow noise)
  double speed_m_per_s = 1.0;           ///< --speed, > 0
  double rate_hz = 50;                  ///< --rate, > 0 (dt = 1 / rate)
  double distance_m = 1.0;              ///< --distance: desired wall distance, > 0
  double altitude_m = 1.0;              ///< --altitude: desired ground clearance, > 0
  double gain_k_s = 1.0;                ///< --gain: k of theta_r = atan(k (mu_r - mu)), > 0
  double steering_gain_per_s = 0.5;     ///< --steering-gain: rate = gain * q, > 0
  bool distance_control = true;         ///< false: --no-distance-control
  control::PlaneSide side = control::PlaneSide::kAuto;  ///< --side (wall law)
  Laws3D laws = Laws3D::kAuto;          ///< --laws
  std::size_t n_azimuth = 64, n_elevation = 32;  ///< --sphere-grid AxE
  double flow_noise_rad_per_s = 0;      ///< --flow-noise, >= 0
  double flow_noise_rel = 0;            ///< --flow-noise-rel, >= 0 (not both)
  double radius_m = 0.2;                ///< --radius: clearance <= radius is a collision
  double max_pitch_rad = 0.7853981633974483;  ///< --max-pitch, in (0, pi/2]
  /// --wall-band, --ground-band: elevation half-width of the yaw law's (B) and the
  /// pitch law's (P) band integrals, in (0, pi/2] (WallFollower3DParams::band_half_width_rad;
  /// pi/2 is the paper's full band). Defaults 45 and 30 deg keep the floor out of the
  /// yaw law and the walls out of the pitch law (docs/paper-3d.md Section 7b).
  double wall_band_rad = 0.7853981633974483;
  double ground_band_rad = 0.5235987755982988;
  std::string sensor = "ideal";         ///< --sensor: "ideal" or "rendered"
  // The rendered sensor only (apps/sim/rendered_sphere_sensor.h).
  std::string camera = "equirect:256x128";  ///< --camera: a full-sphere camera spec
  std::string flow_method = "dis-fast";     ///< --flow: vision::FlowMethodNames()
  int flow_threads = 1;                     ///< --flow-threads, >= 1
  double image_noise_grey_levels = 0;       ///< --image-noise, >= 0
  double gyro_noise_rad_per_s = 0;          ///< --gyro-noise, >= 0
  Eigen::Vector3d gyro_bias_rad_per_s{0, 0, 0};  ///< --gyro-bias (body frame)
};

/// Throws std::invalid_argument naming the first bad setting (cheap, before the
/// world loads).
void ValidateSim3DConfig(const Sim3DConfig& config);

/// The configuration as JSON (SI units).
nlohmann::ordered_json Sim3DConfigJson(const Sim3DConfig& config);

/// The header row of trajectory.csv: the 2D columns (t,x,y,z,yaw,q,yaw_rate,mu,
/// theta_r,cost,clearance,collision,valid_fraction,side) then pitch, pitch_rate,
/// q_pitch, mu_ground, theta_r_pitch, altitude.
std::string Trajectory3DHeader();
/// One row: fixed precision, identical runs give identical bytes. The 2D columns hold
/// the wall law's values (zeros when it does not steer), valid_fraction its usable
/// fraction (the terrain law's when only it steers).
std::string Trajectory3DRow(const ClosedLoop3DSample& sample, bool collision, Laws3D laws);

/// Runs to config.duration_s (or a collision, or options.should_stop) and writes the
/// outputs (options.write_video is rejected: no 3D video). Throws, before creating
/// anything, on a bad config, an unknown world or a start inside or touching a
/// surface. Returns summary.json's content.
nlohmann::ordered_json RunSim3D(const Sim3DConfig& config, const SimRunOptions& options);
nlohmann::ordered_json RunSim3D(const worlds::World& world, const Sim3DConfig& config,
                                const SimRunOptions& options);

}  // namespace wallflow::loop
