// Google Benchmark of the 3D closed loop on the ideal sphere sensor in the built-in
// canyon at 64 x 32: per step two ray-cast sphere grids (B and pitch frame P), the
// wall and terrain laws and the vehicle step; and the same loop on the rendered sphere
// sensor (equirect 256 x 128, dis-fast, both grids). Reports steps per second; the
// rendered one also its stage times per step (ms, wall clock).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>

#include "apps/sim/closed_loop_3d.h"
#include "apps/sim/rendered_sphere_sensor.h"
#include "worlds/world.h"

namespace {

using namespace wallflow;

void BM_ClosedLoop3DCanyon(benchmark::State& state) {
  worlds::World w = worlds::MakeBuiltinWorld("canyon");
  const control::Vehicle3DState start{w.start.p_WB, w.start.yaw_rad, 0.0};
  const render::Scene scene(std::move(w.meshes), std::move(w.materials));
  loop::ClosedLoop3DOptions o;
  o.n_azimuth = static_cast<std::size_t>(state.range(0));
  o.n_elevation = o.n_azimuth / 2;
  o.steer_pitch = state.range(1) != 0;
  o.duration_s = 1.0;  // 51 samples per run (t = 0 included)
  std::size_t steps = 0;
  for (auto _ : state) {
    const loop::ClosedLoop3DResult r = loop::RunClosedLoop3D(scene, start, o);
    steps += r.samples.size();
    benchmark::DoNotOptimize(r.samples.data());
  }
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.SetLabel(o.steer_pitch ? "yaw + pitch (two grids)" : "yaw only (one grid)");
}
BENCHMARK(BM_ClosedLoop3DCanyon)->Args({64, 1})->Args({64, 0})->Unit(benchmark::kMillisecond);

void BM_ClosedLoop3DCanyonRendered(benchmark::State& state) {
  worlds::World w = worlds::MakeBuiltinWorld("canyon");
  const control::Vehicle3DState start{w.start.p_WB, w.start.yaw_rad, 0.0};
  const render::Scene scene(std::move(w.meshes), std::move(w.materials));
  loop::ClosedLoop3DOptions o;
  o.duration_s = 1.0;  // 51 steps per run; the sensor (renderer, textures) is built once
  loop::RenderedSphereSensorParams p;
  p.camera = "equirect:" + std::to_string(state.range(0)) + "x" + std::to_string(state.range(0) / 2);
  loop::RenderedSphereSensor sensor(scene, p);
  std::size_t steps = 0;
  for (auto _ : state) {
    const loop::ClosedLoop3DResult r = loop::RunClosedLoop3D(scene, sensor, start, o);
    steps += r.samples.size();
    benchmark::DoNotOptimize(r.samples.data());
  }
  const loop::StageTimes& t = sensor.stage_times();
  const double n = static_cast<double>(std::max<std::size_t>(steps, 1));
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["render_ms"] = t.render_ms / n;
  state.counters["flow_ms"] = t.flow_ms / n;
  state.counters["resample_ms"] = t.resample_ms / n;
  state.SetLabel(p.camera + ", dis-fast, yaw + pitch");
}
BENCHMARK(BM_ClosedLoop3DCanyonRendered)->Arg(256)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
