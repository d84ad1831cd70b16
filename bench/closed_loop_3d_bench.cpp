// Google Benchmark of the 3D closed loop on the ideal sphere sensor in the built-in
// canyon at 64 x 32: per step two ray-cast sphere grids (B and pitch frame P), the
// wall and terrain laws and the vehicle step. Reports steps per second.
#include <benchmark/benchmark.h>

#include "apps/loop/closed_loop_3d.h"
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

}  // namespace

BENCHMARK_MAIN();
