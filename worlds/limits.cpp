#include "worlds/limits.h"

#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

namespace wallflow::worlds {

void CheckWorldLimits(const World& world, const std::string& who) {
  std::size_t triangles = 0;
  for (const auto& m : world.meshes) {
    triangles += m.triangles.size();
    for (const auto& p : m.positions_W) {
      if (!(p.cast<double>().cwiseAbs().maxCoeff() <= kMaxWorldCoordinate_m)) {
        throw std::runtime_error(fmt::format(
            "{}: mesh '{}' has a vertex at ({:.6g}, {:.6g}, {:.6g}) m, beyond the limit of "
            "{:g} m from the origin on an axis (kMaxWorldCoordinate_m; scale the scene down)",
            who, m.name, p.x(), p.y(), p.z(), kMaxWorldCoordinate_m));
      }
    }
  }
  CheckTriangleBudget(0, static_cast<double>(triangles), who);
  if (!(world.start.p_WB.cwiseAbs().maxCoeff() <= kMaxWorldCoordinate_m)) {
    throw std::runtime_error(fmt::format("{}: start position beyond {:g} m (kMaxWorldCoordinate_m)",
                                         who, kMaxWorldCoordinate_m));
  }
}

void CheckTriangleBudget(std::size_t have, double more, const std::string& who) {
  const double total = static_cast<double>(have) + more;
  if (!(total <= static_cast<double>(kMaxWorldTriangles))) {
    throw std::runtime_error(fmt::format(
        "{}: {:.6g} triangles, more than the limit of {} per world (kMaxWorldTriangles)", who,
        total, kMaxWorldTriangles));
  }
}

void CheckFeatureSize(double feature_size_m, const std::string& who) {
  if (!(feature_size_m >= kMinFeatureSize_m && feature_size_m <= kMaxFeatureSize_m)) {
    throw std::runtime_error(fmt::format(
        "{}: feature_size_m must lie in [{:g}, {:g}] m (kMinFeatureSize_m, kMaxFeatureSize_m), "
        "got {:g}",
        who, kMinFeatureSize_m, kMaxFeatureSize_m, feature_size_m));
  }
}

void ThrowIfInterrupted(const LoadOptions& options, const std::string& name) {
  if (options.interrupted && options.interrupted()) {
    throw std::runtime_error("interrupted while loading " + name);
  }
}

}  // namespace wallflow::worlds
