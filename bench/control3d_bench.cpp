// Google Benchmark of the 3D controller: one WallFollower3D::Update (band quadrature,
// mu3, shift identity, q) on a 64 x 32 sphere grid, full flow and with a textureless
// patch; the terrain follower's resampling from the body grid; and one step of the
// ideal analytic closed loop (both sensors, both laws, vehicle).
#include <benchmark/benchmark.h>

#include <random>

#include "control/single_plane.h"
#include "control/terrain_follower.h"
#include "control/wall_follower_3d.h"

namespace {

using namespace wallflow::control;

SphereFlow NoisyPlaneFlow(std::size_t na, std::size_t ne, bool patch) {
  const SphereGrid grid(na, ne);
  SphereFlow f = PlaneSphereFlow(grid, PlaneNormal_S(0.3, 0.2), 1.0, Eigen::Vector3d::UnitX());
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.03);
  for (auto& v : f.flow_B) v += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  if (patch) {
    for (std::size_t j = ne / 2; j < ne / 2 + ne / 8; ++j) {
      for (std::size_t i = 0; i < na / 16; ++i) f.valid[grid.index(i, j)] = 0;
    }
  }
  return f;
}

void BM_WallFollower3DUpdate(benchmark::State& state) {
  const auto na = static_cast<std::size_t>(state.range(0)), ne = na / 2;
  WallFollower3DParams p;
  const WallFollower3D wf(SphereGrid(na, ne), p);
  const SphereFlow f = NoisyPlaneFlow(na, ne, state.range(1) != 0);
  for (auto _ : state) {
    Command3D c = wf.Update(f);
    benchmark::DoNotOptimize(c);
  }
  state.SetLabel(state.range(1) ? "textureless patch" : "full flow");
}
BENCHMARK(BM_WallFollower3DUpdate)->Args({64, 0})->Args({64, 1})->Args({256, 0});

void BM_ResampleToPitchFrame(benchmark::State& state) {
  const SphereFlow f = NoisyPlaneFlow(64, 32, false);
  const SphereGrid grid_P(64, 32);
  const SphereResampler resampler(f.grid, PitchFrame_R_BP(), grid_P);
  for (auto _ : state) {
    SphereFlow r = resampler.Resample(f);
    benchmark::DoNotOptimize(r.flow_B.data());
  }
}
BENCHMARK(BM_ResampleToPitchFrame);

void BM_AnalyticClosedLoopStep(benchmark::State& state) {
  AnalyticScene3D scene;
  scene.planes.push_back({Eigen::Vector3d(0, 0, -1), 0.0});
  scene.planes.push_back({Eigen::Vector3d(0, 1, 0), 2.0});
  FlightOptions3D o;
  o.steer_pitch = true;
  o.duration_s = 0.0;  // one sample: sense both grids, both laws
  const Vehicle3DState s{Eigen::Vector3d(0, 0, 1), 0.2, 0.0};
  for (auto _ : state) {
    FlightLog3D log = FlyAnalytic(scene, s, o);
    benchmark::DoNotOptimize(log.samples.data());
  }
}
BENCHMARK(BM_AnalyticClosedLoopStep);

}  // namespace

BENCHMARK_MAIN();
