#include "worlds/limits.h"

#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

namespace wallflow::worlds {

std::size_t TriangleLimit(const LoadOptions& options) {
  if (options.max_triangles > kMaxTrianglesOverride) {
    throw std::runtime_error(fmt::format("max_triangles {} is above {} (kMaxTrianglesOverride)",
                                         options.max_triangles, kMaxTrianglesOverride));
  }
  return options.max_triangles > 0 ? options.max_triangles : kMaxWorldTriangles;
}

void CheckWorldLimits(const World& world, const std::string& who, std::size_t max_triangles) {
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
  CheckTriangleBudget(0, static_cast<double>(triangles), who, max_triangles);
  if (!(world.start.p_WB.cwiseAbs().maxCoeff() <= kMaxWorldCoordinate_m)) {
    throw std::runtime_error(fmt::format("{}: start position beyond {:g} m (kMaxWorldCoordinate_m)",
                                         who, kMaxWorldCoordinate_m));
  }
}

void CheckTriangleBudget(std::size_t have, double more, const std::string& who,
                         std::size_t limit) {
  const double total = static_cast<double>(have) + more;
  if (!(total <= static_cast<double>(limit))) {
    throw std::runtime_error(fmt::format(
        "{}: {:.6g} triangles, more than the limit of {} per world ({}; --max-triangles N "
        "raises it where the memory allows, about 150 bytes a triangle)",
        who, total, limit, limit == kMaxWorldTriangles ? "kMaxWorldTriangles" : "--max-triangles"));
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
