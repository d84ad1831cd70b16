// Google Benchmark of the 2D controller: one WallLaw2D::Update at the paper's
// 80 bearings (full flow, and with a textureless gap that forces the Section 3
// form), for each singular-angle treatment and the switching mode; and one step of
// the composed WallController2D at each preset (the robust one fills the gaps).
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>

#include "control/qcurve.h"
#include "control/single_wall.h"
#include "control/wall_controller_2d.h"
#include "control/wall_law_2d.h"

namespace {

using namespace wallflow::control;

CircleFlow NoisyFlow(std::size_t n, bool gap) {
  const BearingGrid grid(n);
  CircleFlow f = SingleWallCircleFlow(grid, 0.3, 1.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.03);
  for (double& v : f.flow_rad_per_s) v += noise(rng);
  if (gap) {
    const double d = std::numbers::pi / 180;
    const auto mask = MaskFromRanges(grid, {{0, 40 * d}, {100 * d, 130 * d}, {180 * d, 359 * d}});
    f.valid = mask;
  }
  return f;
}

void BM_Update(benchmark::State& state) {
  WallLaw2DParams p;
  p.side = state.range(1) ? WallSide::kAuto : WallSide::kLeft;
  p.derivative_form = static_cast<DerivativeForm>(state.range(2));
  const WallLaw2D wf(p);
  const CircleFlow f = NoisyFlow(80, state.range(0) != 0);
  for (auto _ : state) {
    Command2D c = wf.Update(f);
    benchmark::DoNotOptimize(c);
  }
  state.SetItemsProcessed(state.iterations());
}
// Args: gap (0 full / 1 textureless gap), switching (0 left / 1 auto),
// derivative form (0 paper tan, 1 regularised tan, 2 model fit).
BENCHMARK(BM_Update)
    ->ArgNames({"gap", "auto", "form"})
    ->Args({0, 1, 1})  // the defaults
    ->Args({0, 0, 1})
    ->Args({1, 1, 1})
    ->Args({0, 1, 0})
    ->Args({0, 1, 2});

void BM_ControllerStep(benchmark::State& state) {
  const auto preset = state.range(1) ? ControllerPreset::kRobust : ControllerPreset::kPaper;
  WallController2D controller(PresetParams(preset));
  const CircleFlow f = NoisyFlow(80, state.range(0) != 0);
  for (auto _ : state) {
    ControlStep2D s = controller.Step(f, 0.0, 0.5, 0.05);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
// Args: gap (0 full / 1 textureless gaps), preset (0 paper / 1 robust).
BENCHMARK(BM_ControllerStep)
    ->ArgNames({"gap", "robust"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1});

}  // namespace

BENCHMARK_MAIN();
