#pragma once
/// \file
/// `wallflow sense` as a library: one measurement of the circle flow at a pose
/// in a world, and what the wall follower makes of it.

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "apps/loop/ideal_sensor.h"
#include "apps/loop/outputs.h"
#include "control/wall_follower_2d.h"
#include "worlds/world.h"

namespace wallflow::loop {

struct SenseConfig {
  std::string world = "corner_room";
  Eigen::Vector3d p_WB{0, 0, 1};     ///< Body origin (m).
  double yaw_rad = 0, pitch_rad = 0, roll_rad = 0;  ///< R_WB = Rz(yaw) Ry(-pitch) Rx(roll).
  double speed_m_per_s = 1.0;        ///< Along +x_B.
  Eigen::Vector3d w_WB_B{0, 0, 0};   ///< Angular velocity (rad/s), body frame.
  std::string sensor = "ideal";
  IdealSensorParams sensor_params;
  std::uint64_t seed = 1;
  control::WallFollower2DParams follower;  ///< side, distance control, mu_r.
};

/// R_WB from yaw (about +Z_W), pitch (positive nose up) and roll (about +x_B, positive
/// right side down): R_WB = Rz(yaw) Ry(-pitch) Rx(roll).
Eigen::Matrix3d RotationFromYawPitchRoll(double yaw_rad, double pitch_rad, double roll_rad);

struct SenseResult {
  IdealMeasurement measurement;
  control::Command2D command;
  double clearance_m = 0;
  std::string world_name;
};

/// Throws std::invalid_argument on a bad config (non-finite values, unknown
/// sensor), std::runtime_error on a world that does not load.
SenseResult Sense(const SenseConfig& config);

/// circle.csv (alpha_rad,flow,valid) and summary.json into `out`.
void WriteSenseOutputs(const SenseConfig& config, const SenseResult& result, const OutputDir& out);

}  // namespace wallflow::loop
