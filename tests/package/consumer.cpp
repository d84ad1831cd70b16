// Uses every library of the installed package through the umbrella header and
// checks what each computes against a closed form; exits non-zero on a mismatch.
#include <wallflow/wallflow.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace {

int failures = 0;

void Check(bool ok, const std::string& what) {
  std::printf("%s: %s\n", ok ? "ok" : "FAILED", what.c_str());
  if (!ok) ++failures;
}

}  // namespace

int main() {
  using namespace wallflow;
  Check(version() == EXPECTED_VERSION, "wallflow::version() is " + std::string(version()));

  // control: on the exact flow of a single wall on the left at theta = 0, mu =
  // 0.5 1/s, the paper's controller estimates mu and holds the heading (q = 0).
  const control::BearingGrid grid(80);
  const control::CircleFlow flow = control::SingleWallCircleFlow(grid, 0.0, 0.5);
  control::WallLaw2DParams p;
  p.side = control::WallSide::kLeft;
  p.distance_control = false;
  control::WallController2D controller(control::PresetParams(control::ControllerPreset::kPaper, p));
  const control::Command2D k = controller.Step(flow, 0.0, 0.5, 0.05).command;
  Check(std::abs(k.mu_per_s - 0.5) < 1e-9, "mu of the single-wall flow is 0.5 1/s");
  Check(std::abs(k.q) < 1e-9, "q = 0 parallel to the wall at theta_r = 0");

  // worlds + render + vision: the corridor's start is 1 m from the wall on its
  // left; the panorama's column nearest azimuth +90 deg at the horizon sees it
  // at 1 / (cos(half a column) cos(half a row)) m at most.
  const worlds::World world = worlds::LoadWorld("corridor");
  const render::Scene scene(world.meshes, world.materials);
  const vision::CameraRig rig{vision::CameraModel::Parse("equirect:1024x512")};
  const render::Renderer renderer(scene, rig);
  const render::RenderedFrame frame =
      renderer.Render(render::BodyPose(world.start.p_WB, world.start.yaw_rad));
  const float left = frame.depth_m.at<float>(255, 255);  // u + 0.5 = W/4 - 0.5: alpha just over pi/2
  Check(std::abs(left - 1.0f) < 2e-5f, "depth to the left wall is 1 m (got " + std::to_string(left) + ")");

  // sim: ten seconds of the closed loop on the ideal sensor stay clear of the walls.
  loop::SimConfig config;
  config.world = "corridor";
  config.sensor = "ideal";
  config.duration_s = 10.0;
  loop::ClosedLoop2D sim(world, config);
  double min_clearance = INFINITY;
  while (sim.steps_done() < sim.steps_total()) min_clearance = std::min(min_clearance, sim.Step().clearance_m);
  Check(sim.steps_done() == 200 && sim.collisions() == 0 && min_clearance > 0.5,
        "200 steps in the corridor without a collision (min clearance " + std::to_string(min_clearance) + " m)");
  return failures == 0 ? 0 : 1;
}
