#pragma once
/// \file
/// The limits a world must respect, named so that errors can cite them. They
/// keep hostile or mistaken scenes from exhausting memory, losing float
/// precision or sending the renderer's texture lookups out of range.

#include <cstddef>
#include <string>

#include "worlds/world.h"

namespace wallflow::worlds {

/// Largest |x|, |y| or |z| of any vertex (m). Vertices are stored as floats:
/// at 1e5 m their spacing is 8 mm, a vehicle's clearance is no longer
/// resolved beyond that. A larger scene can be brought in with a YAML `scale`.
inline constexpr double kMaxWorldCoordinate_m = 1e5;
/// Largest number of triangles in a world (each costs about 150 bytes across
/// the meshes, Embree's BVH and the renderer's shading records).
inline constexpr std::size_t kMaxWorldTriangles = 4'000'000;
/// Physical range of a procedural texture's feature size (m): below 1 mm a
/// texel is finer than float texture coordinates resolve over a 100 m wall.
inline constexpr double kMinFeatureSize_m = 1e-3;
inline constexpr double kMaxFeatureSize_m = 1e3;

/// Largest value --max-triangles (LoadOptions::max_triangles) may raise the
/// triangle limit to: triangle indices are 32-bit in Embree.
inline constexpr std::size_t kMaxTrianglesOverride = 1'000'000'000;

/// The triangle limit in force: options.max_triangles, or kMaxWorldTriangles.
std::size_t TriangleLimit(const LoadOptions& options);

/// Throws std::runtime_error "who: ..." naming the limit if a vertex lies
/// beyond kMaxWorldCoordinate_m or the world has more than `max_triangles`.
void CheckWorldLimits(const World& world, const std::string& who,
                      std::size_t max_triangles = kMaxWorldTriangles);

/// Throws std::runtime_error "who: ..." if adding `more` triangles to a world
/// that has `have` would exceed `limit` (checked before allocating).
void CheckTriangleBudget(std::size_t have, double more, const std::string& who,
                         std::size_t limit = kMaxWorldTriangles);

/// Throws std::runtime_error "who: ..." if feature_size_m lies outside
/// [kMinFeatureSize_m, kMaxFeatureSize_m].
void CheckFeatureSize(double feature_size_m, const std::string& who);

/// Throws std::runtime_error "interrupted while loading NAME" if the
/// options' interruption check says so.
void ThrowIfInterrupted(const LoadOptions& options, const std::string& name);

}  // namespace wallflow::worlds
