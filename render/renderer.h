#pragma once
/// \file
/// Renders a Scene through a camera model: an 8-bit image (BGR and grey), the
/// range along each ray (depth), and a mask of textured surface.
///
/// The camera sits at the body origin, rotated by R_BC (vision::CameraRig), so
/// X_WC = X_WB * (R_BC, 0). Rays are precomputed once per camera (RayTable) and
/// rendered in fixed 16x16-pixel tiles on all cores (oneTBB); every pixel is a
/// function of its own ray only, so the output is bit-identical whatever the
/// number of threads.
///
/// Shading: colour = surface colour x Lambert term, with a fixed world-frame
/// directional light (two-sided: |n . l|), so orientation shows and a surface's
/// brightness does not change as the camera moves (brightness constancy):
/// - Material.texture: the image, UV-mapped (OpenGL convention, t = 0 at the
///   image's bottom), trilinear mip-mapped by the pixel's footprint;
/// - Material.procedural: multi-octave gradient noise on the surface's (u, v) in
///   metres (the mesh's uvs; a planar projection of the hit point along the
///   dominant normal axis where a mesh has none), baked into a periodic
///   mip-mapped tile and filtered by the same footprint, times the albedo;
/// - otherwise (including textureless): flat albedo.
/// The footprint of a pixel is range x (pixel angle) / |cos(incidence)|, the
/// major axis of its ellipse on the surface (isotropic filtering, as OpenGL's
/// non-anisotropic mip-mapping does: grazing surfaces blur rather than alias).
/// Sky (no hit) is a constant flat grey.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "render/scene.h"
#include "render/texture.h"
#include "vision/camera_model.h"

namespace wallflow::render {

/// The unit rays of a camera, in C and per pixel, computed once.
class RayTable {
 public:
  /// Tile side in pixels for rendering.
  static constexpr int kTile = 16;

  explicit RayTable(const vision::CameraRig& rig);

  const vision::CameraRig& rig() const { return rig_; }
  const vision::CameraModel& model() const { return rig_.model; }
  int width() const { return rig_.model.width(); }
  int height() const { return rig_.model.height(); }
  /// Pixel index = row * width + col.
  bool has_ray(int index) const { return has_ray_[index] != 0; }
  /// has_ray for all pixels, row-major: 1 or 0.
  const std::uint8_t* has_ray_data() const { return has_ray_.data(); }
  /// Unit ray in C through the centre of pixel `index` (zero if !has_ray).
  const Eigen::Vector3f& ray_C(int index) const { return rays_C_[index]; }
  /// The pixel's angular size in radians: the larger of the angles between the
  /// rays through the midpoints of its opposite edges.
  float pixel_angle_rad(int index) const { return pixel_angle_rad_[index]; }

  /// Tiles in row-major tile order; each holds the indices of its pixels that
  /// have rays.
  int num_tiles() const { return static_cast<int>(tile_begin_.size()) - 1; }
  std::span<const int> tile_pixels(int tile) const {
    return {tile_pixels_.data() + tile_begin_[tile],
            static_cast<std::size_t>(tile_begin_[tile + 1] - tile_begin_[tile])};
  }
  /// Offset of the tile's first pixel in the packed arrays below: a multiple of
  /// 16, each tile padded to whole 16-ray packets by repeating its last ray.
  int packed_begin(int tile) const { return packed_begin_[tile]; }
  /// The rays in C (x, y, z) and pixel angles of all tiles' pixels, structure of
  /// arrays in tile order: entry packed_begin(t) + k belongs to tile_pixels(t)[k].
  const float* packed_ray_x() const { return packed_x_.data(); }
  const float* packed_ray_y() const { return packed_y_.data(); }
  const float* packed_ray_z() const { return packed_z_.data(); }
  const float* packed_pixel_angle() const { return packed_angle_.data(); }
  /// The rays in C as structure of arrays, row-major by pixel index (zero
  /// where there is no ray).
  const float* ray_x() const { return ray_x_.data(); }
  const float* ray_y() const { return ray_y_.data(); }
  const float* ray_z() const { return ray_z_.data(); }
  /// Pixels without a ray (outside a fisheye's image circle), ascending.
  std::span<const int> no_ray_pixels() const { return no_ray_pixels_; }

 private:
  vision::CameraRig rig_;
  std::vector<Eigen::Vector3f> rays_C_;
  std::vector<std::uint8_t> has_ray_;
  std::vector<float> pixel_angle_rad_;
  std::vector<int> tile_begin_;
  std::vector<int> tile_pixels_;
  std::vector<float> ray_x_, ray_y_, ray_z_;
  std::vector<int> packed_begin_;
  std::vector<float> packed_x_, packed_y_, packed_z_, packed_angle_;
  std::vector<int> no_ray_pixels_;
};

struct RenderOptions {
  /// Mip-map textures by the pixel footprint (anti-aliasing). false samples
  /// level 0 bilinearly: aliased, for measuring what filtering buys.
  bool filter_textures = true;
  float sky_grey = 0.8f;  ///< Flat sky value in [0, 1].
  float ambient = 0.4f;   ///< Lambert: ambient + (1 - ambient) |n . l|.
  Eigen::Vector3f light_dir_W = Eigen::Vector3f(0.3f, 0.5f, 0.81f).normalized();
  /// Shade with the SIMD kernels where the CPU has them (AVX-512, else AVX2).
  /// The bits are the same as the portable kernel's (tested); false forces
  /// the portable one.
  bool simd = true;
  /// With simd: false stops at the AVX2 kernel on an AVX-512 CPU (for tests
  /// and comparisons; the bits are the same).
  bool avx512 = true;
  /// With simd: prefetch the next packet's texels (the bits are the same;
  /// false for measuring what prefetching buys, bench/render_bench.cpp).
  bool prefetch_texels = true;
};

/// One rendered view. Pixels without a ray (outside a fisheye's image circle)
/// are black, +inf depth, not textured.
struct RenderedFrame {
  cv::Mat bgr;       ///< CV_8UC3, linear values x 255, rounded.
  cv::Mat grey;      ///< CV_8UC1, 0.114 B + 0.587 G + 0.299 R of the unrounded colour.
  cv::Mat depth_m;   ///< CV_32FC1, range along each pixel's unit ray, +inf on a miss.
  cv::Mat textured;  ///< CV_8UC1, 255 where the hit surface is not textureless, 0 elsewhere/sky.
};

/// Renders one Scene through one camera. Holds a reference to the scene (which
/// must outlive it) and the textures of its materials (decoded once). Render is
/// const and may be called from several threads. Move-only (owns texture pyramids).
class Renderer {
 public:
  /// Throws std::invalid_argument if a material's procedural feature size is
  /// not > 0. A material naming a texture_source without a texture (a missing
  /// file let through by --allow-missing-textures) renders flat.
  Renderer(const Scene& scene, const vision::CameraRig& rig, const RenderOptions& options = {});
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) = delete;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  /// Renders the view from body pose X_WB. Throws std::invalid_argument if the
  /// pose is not finite.
  RenderedFrame Render(const Eigen::Isometry3d& X_WB) const;

  /// The same into `frame`: its four images are (re)allocated only if their
  /// size or type is wrong, so a frame rendered into again and again costs no
  /// allocation; every pixel is written (same bits as Render(X_WB)). The images
  /// are written in place: a cv::Mat header copied from `frame` earlier shares
  /// their pixels (clone() what must survive the next call).
  void Render(const Eigen::Isometry3d& X_WB, RenderedFrame& frame) const;

  /// Depth only (no shading), e.g. for occlusion tests in frame 2.
  cv::Mat RenderDepth(const Eigen::Isometry3d& X_WB) const;
  /// The same into depth_m (reused if CV_32FC1 of the camera's size).
  void RenderDepth(const Eigen::Isometry3d& X_WB, cv::Mat& depth_m) const;

  const RayTable& rays() const { return *rays_; }
  const RenderOptions& options() const { return options_; }

 private:
  struct Shading;
  const Scene* scene_;
  RenderOptions options_;
  std::unique_ptr<RayTable> rays_;
  std::unique_ptr<Shading> shading_;
};

/// X_WB from position (m) and yaw, pitch, roll (rad), the convention of
/// control/frames.h's RotationFromYawPitchRoll: R_WB = Rz(yaw)
/// Ry(-pitch) Rx(roll), so positive pitch lifts the nose (FLU body) and positive
/// roll lowers the right side.
Eigen::Isometry3d BodyPose(const Eigen::Vector3d& p_WB, double yaw_rad, double pitch_rad = 0.0,
                           double roll_rad = 0.0);

}  // namespace wallflow::render
