#include "apps/loop/sense_run.h"

#include <cmath>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include "apps/loop/closed_loop.h"
#include "render/scene.h"

namespace wallflow::loop {

Eigen::Matrix3d RotationFromYawPitchRoll(double yaw_rad, double pitch_rad, double roll_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

SenseResult Sense(const SenseConfig& c) {
  if (c.sensor != "ideal") {
    throw std::invalid_argument(
        c.sensor == "rendered"
            ? std::string("--sensor rendered: the rendered sensor is not available yet; use ideal")
            : fmt::format("--sensor: expected ideal, got '{}'", c.sensor));
  }
  if (!c.p_WB.allFinite() || !std::isfinite(c.yaw_rad) || !std::isfinite(c.pitch_rad) ||
      !std::isfinite(c.roll_rad)) {
    throw std::invalid_argument("--pose: values must be finite");
  }
  if (!std::isfinite(c.speed_m_per_s)) {
    throw std::invalid_argument(fmt::format("--velocity: must be finite, got {}", c.speed_m_per_s));
  }
  if (!c.w_WB_B.allFinite()) throw std::invalid_argument("--angular-velocity: values must be finite");
  const control::WallFollower2D follower(c.follower);  // Validates its parameters.
  const worlds::World world = worlds::LoadWorld(c.world);
  const render::Scene scene(world.meshes, world.materials);
  const IdealSensor2D sensor(scene, c.sensor_params);
  std::mt19937_64 rng(c.seed);
  SenseResult r;
  r.world_name = world.name;
  r.measurement = sensor.Measure(RotationFromYawPitchRoll(c.yaw_rad, c.pitch_rad, c.roll_rad),
                                 c.p_WB, Eigen::Vector3d(c.speed_m_per_s, 0, 0), rng);
  r.command = follower.Update(r.measurement.flow);
  r.clearance_m = scene.Clearance(c.p_WB);
  return r;
}

void WriteSenseOutputs(const SenseConfig& c, const SenseResult& r, const OutputDir& out) {
  const auto& f = r.measurement.flow;
  std::string csv = "alpha_rad,flow,valid\n";
  for (std::size_t i = 0; i < f.size(); ++i) {
    csv += fmt::format("{:.17g},{:.17g},{}\n", f.grid.alpha_rad(i), f.flow_rad_per_s[i],
                       f.valid[i] ? 1 : 0);
  }
  WriteFileAtomic(out.Path("circle.csv"), csv);
  const auto& k = r.command;
  nlohmann::ordered_json j;
  j["world"] = r.world_name;
  j["sensor"] = c.sensor;
  j["pose"] = {c.p_WB.x(), c.p_WB.y(), c.p_WB.z(), c.yaw_rad, c.pitch_rad, c.roll_rad};
  j["velocity_m_per_s"] = c.speed_m_per_s;
  j["angular_velocity_rad_per_s"] = {c.w_WB_B.x(), c.w_WB_B.y(), c.w_WB_B.z()};
  j["derotation"] = "exact (ideal sensor: rotational flow removed)";
  j["bearings"] = f.size();
  j["mu"] = k.mu_per_s;
  j["q"] = k.q;
  j["yaw_rate_rad_per_s"] = k.yaw_rate_rad_per_s;
  j["E"] = k.cost;
  j["theta_r"] = k.theta_ref_rad;
  j["side"] = WallSideName(k.side);
  j["flow_available"] = k.flow_available;
  j["valid_fraction"] = f.valid_fraction();
  j["usable_fraction"] = k.usable_fraction;
  j["noise_sigma_rad_per_s"] = r.measurement.noise_sigma_rad_per_s;
  j["clearance_m"] = r.clearance_m;
  j["seed"] = c.seed;
  WriteFileAtomic(out.Path("summary.json"), j.dump(2) + "\n");
}

}  // namespace wallflow::loop
