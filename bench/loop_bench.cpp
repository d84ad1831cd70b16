// The 2D closed loop's speed: steps/s and rays/s of the ideal-sensor loop,
// next to the raw Embree ray rate (16-wide packets through render::Scene) and
// the clearance point query, all in the built-in corner room.
//   build/bin/loop_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "apps/sim/closed_loop.h"
#include "control/frames.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace {
using namespace wallflow;

const worlds::World& Room() {
  static const worlds::World w = worlds::MakeBuiltinWorld("corner_room");
  return w;
}

// Raw rays: 80 horizontal rays from random interior points, as the sensor casts them.
void BM_EmbreeRanges80(benchmark::State& state) {
  const render::Scene scene(Room().meshes, Room().materials);
  std::vector<Eigen::Vector3f> dirs(80);
  for (int i = 0; i < 80; ++i) {
    const double a = kTwoPi * (i + 0.5) / 80;
    dirs[i] = Eigen::Vector3f(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0);
  }
  std::vector<float> ranges(80);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> ux(1.0, 9.0), uy(1.0, 3.0);
  std::vector<Eigen::Vector3d> origins(1024);
  for (auto& o : origins) o = Eigen::Vector3d(ux(rng), uy(rng), 1.0);
  std::size_t k = 0;
  for (auto _ : state) {
    scene.Ranges(origins[k++ & 1023], dirs, ranges);
    benchmark::DoNotOptimize(ranges.data());
  }
  state.counters["rays_per_s"] =
      benchmark::Counter(80.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EmbreeRanges80);

void BM_Clearance(benchmark::State& state) {
  const render::Scene scene(Room().meshes, Room().materials);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> ux(1.0, 9.0), uy(1.0, 3.0);
  std::vector<Eigen::Vector3d> points(1024);
  for (auto& p : points) p = Eigen::Vector3d(ux(rng), uy(rng), 1.0);
  std::size_t k = 0;
  const double bound = state.range(0) > 0 ? 2.0 : 1e30;
  for (auto _ : state) benchmark::DoNotOptimize(scene.Clearance(points[k++ & 1023], bound));
  state.counters["queries_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Clearance)->Arg(0)->Arg(1);

// One closed-loop step: 80 rays, the controller (auto side: both references),
// the exact unicycle step, the bounded clearance query.
void BM_ClosedLoopStep(benchmark::State& state) {
  loop::SimConfig c;
  c.duration_s = 1e7;  // Never reached: the benchmark decides the step count.
  c.flow_noise_rel = state.range(0) > 0 ? 0.116 : 0.0;
  loop::ClosedLoop2D l(Room(), c);
  for (auto _ : state) benchmark::DoNotOptimize(l.Step());
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["rays_per_s"] = benchmark::Counter(
      80.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ClosedLoopStep)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
