// Test helpers shared by the rendered-sensor tests: a built-in world with its
// scene, and the relative error of a measured circle flow against the ideal one.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>

#include "control/circle_flow.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace wallflow::loop::rendered_test {

/// A built-in world and the Embree scene built from it.
struct Scenario {
  worlds::World world;
  render::Scene scene;
  explicit Scenario(const std::string& name)
      : world(worlds::MakeBuiltinWorld(name)),
        scene(std::move(world.meshes), std::move(world.materials)) {}
};

struct CircleComparison {
  /// RMS(measured - ideal) / mean |ideal| over the bearings valid in both; +inf
  /// when no bearing is (so that a bound on it fails rather than passes).
  double rms_rel = std::numeric_limits<double>::infinity();
  /// Bearings valid in both, as a fraction of those the ideal sensor measures.
  double valid_fraction = 0.0;
};

inline CircleComparison CompareCircleFlow(const control::CircleFlow& measured,
                                          const control::CircleFlow& ideal) {
  double sq = 0.0, mean_abs = 0.0;
  std::size_t n = 0, n_ideal = 0;
  for (std::size_t i = 0; i < ideal.size(); ++i) {
    if (!ideal.valid[i]) continue;
    ++n_ideal;
    if (!measured.valid[i]) continue;
    const double d = measured.flow_rad_per_s[i] - ideal.flow_rad_per_s[i];
    sq += d * d;
    mean_abs += std::abs(ideal.flow_rad_per_s[i]);
    ++n;
  }
  CircleComparison c;
  if (n_ideal > 0) c.valid_fraction = double(n) / double(n_ideal);
  if (n > 0) c.rms_rel = std::sqrt(sq / double(n)) / (mean_abs / double(n));
  return c;
}

}  // namespace wallflow::loop::rendered_test
