#pragma once
/// \file
/// An Embree scene over a world's meshes: ray casting, clearance, collision.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "render/mesh.h"

namespace wallflow::render {

/// The first surface a ray meets.
struct Hit {
  float range_m = 0.0f;         ///< Distance along the unit ray direction.
  unsigned mesh = 0;            ///< Index of the mesh (= Embree geometry id).
  unsigned triangle = 0;        ///< Triangle index within the mesh.
  float bary_u = 0.0f;          ///< Embree barycentrics: p = (1-u-v) p0 + u p1 + v p2.
  float bary_v = 0.0f;
  Eigen::Vector3f normal_W{0, 0, 1};  ///< Unnormalised geometric normal.
};

/// Up to 16 rays from one origin, structure of arrays (unit directions, world
/// frame): the renderer's packets, handed to Embree without reshuffling.
struct RayPacket16 {
  alignas(64) float dir_x[16];
  alignas(64) float dir_y[16];
  alignas(64) float dir_z[16];
};

/// The hits of a RayPacket16, structure of arrays (the fields of Hit without
/// the normal). A ray that escapes has range_m = +inf and mesh = kNoHit.
struct HitPacket16 {
  static constexpr unsigned kNoHit = ~0u;
  alignas(64) float range_m[16];
  alignas(64) unsigned mesh[16];
  alignas(64) unsigned triangle[16];
  alignas(64) float bary_u[16];
  alignas(64) float bary_v[16];
};

/// Owns an Embree device and committed scene built from meshes (copied in).
/// Move-only. All query functions are const and safe to call from many threads.
class Scene {
 public:
  /// Throws std::runtime_error if a mesh has an out-of-range index or a
  /// non-finite vertex (naming the mesh), or if Embree fails.
  Scene(std::vector<Mesh> meshes, std::vector<Material> materials);
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  const std::vector<Mesh>& meshes() const;
  const std::vector<Material>& materials() const;
  const Material& material_of(unsigned mesh) const;

  /// Axis-aligned bounds of all vertices, world frame.
  Eigen::AlignedBox3d bounds_W() const;

  /// Closest hit along origin_W + t dir_W, t in (0, max_range_m]; dir_W unit.
  std::optional<Hit> Intersect(const Eigen::Vector3d& origin_W, const Eigen::Vector3d& dir_W,
                               double max_range_m = 1e30) const;

  /// Ranges for many unit rays from one origin (16-wide Embree packets inside;
  /// each range equals Intersect's bit for bit). ranges_m[i] = +inf where ray i
  /// escapes. Sizes must match (std::invalid_argument otherwise).
  void Ranges(const Eigen::Vector3d& origin_W, std::span<const Eigen::Vector3f> dirs_W,
              std::span<float> ranges_m) const;

  /// Full hits for many rays (origins may differ; 16-wide packets, so keep
  /// neighbouring rays coherent); for the renderer and the ideal sensor.
  /// Sizes must match (std::invalid_argument otherwise).
  void IntersectMany(std::span<const Eigen::Vector3f> origins_W,
                     std::span<const Eigen::Vector3f> dirs_W,
                     std::span<std::optional<Hit>> hits) const;

  /// One 16-wide Embree packet from origin_W: lanes [0, n) of rays, n in
  /// [1, 16] (lanes >= n are masked off, their directions ignored, and left as
  /// misses in hits). Each lane's hit equals
  /// IntersectMany's for the same ray. No allocation, no checks beyond n.
  void IntersectPacket(const Eigen::Vector3f& origin_W, const RayPacket16& rays, int n,
                       HitPacket16& hits) const;

  /// Distance from p_W to the nearest surface point, or +inf if nothing lies
  /// within max_radius_m (Embree point query, exact closest point on each
  /// candidate triangle, float precision: ~1e-6 m at 10 m).
  double Clearance(const Eigen::Vector3d& p_W, double max_radius_m = 1e30) const;

  /// Occluded test for a segment (shadow-ray style).
  bool SegmentBlocked(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The nearest wall seen from a point at a height: its direction and the heading's
/// angle to it (the metrics of a 2D flight, and the truth columns of its trajectory).
struct WallGeometry {
  bool valid = false;              ///< false: no surface in range, or no horizontal gradient.
  Eigen::Vector2d away_W{0, 0};    ///< Unit gradient of the clearance field (away from the wall).
  double heading_error_rad = 0.0;  ///< asin(heading . away_W), in [-pi/2, pi/2].
  /// The heading relative to that wall in the paper's left-wall convention
  /// (EQUATIONS.md (4)): pi/2 minus the wall's body bearing, in [0, 2 pi).
  /// 0: parallel with the wall on the left; pi: parallel with it on the right.
  double theta_rad = 0.0;
};

/// From the scene's distance field at (p_W, height_m): central differences at 1 mm
/// of Scene::Clearance bounded by clearance_m (the clearance at the point) + 2 mm;
/// yaw_rad is the heading in W.
WallGeometry NearestWall(const Scene& scene, const Eigen::Vector2d& p_W, double height_m,
                         double yaw_rad, double clearance_m);

}  // namespace wallflow::render
