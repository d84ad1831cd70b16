#include "render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace wallflow::render {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Cosines of incidence below this are clamped when estimating the footprint:
/// a surface seen exactly edge-on would otherwise ask for an infinite blur.
constexpr float kMinCosIncidence = 0.02f;

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

RayTable::RayTable(const vision::CameraRig& rig) : rig_(rig) {
  const int w = width(), h = height();
  const std::size_t n = static_cast<std::size_t>(w) * h;
  rays_C_.assign(n, Eigen::Vector3f::Zero());
  has_ray_.assign(n, 0);
  pixel_angle_rad_.assign(n, 0.0f);
  const vision::CameraModel& cam = rig_.model;
  tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& rows) {
  for (int r = rows.begin(); r != rows.end(); ++r) {
    for (int c = 0; c < w; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * w + c;
      const Eigen::Vector2d centre(c + 0.5, r + 0.5);
      const auto ray = cam.PixelToRay(centre);
      if (!ray) continue;
      has_ray_[i] = 1;
      rays_C_[i] = ray->cast<float>();
      // Angular size from the rays through the midpoints of opposite edges; at
      // an image border (or a fisheye rim) the missing side is mirrored.
      double extent = 0.0;
      for (const Eigen::Vector2d& step : {Eigen::Vector2d(0.5, 0.0), Eigen::Vector2d(0.0, 0.5)}) {
        const auto a = cam.PixelToRay(centre - step), b = cam.PixelToRay(centre + step);
        double angle = 0.0;
        if (a && b) angle = AngleBetween(*a, *b);
        else if (a) angle = 2.0 * AngleBetween(*a, *ray);
        else if (b) angle = 2.0 * AngleBetween(*b, *ray);
        extent = std::max(extent, angle);
      }
      pixel_angle_rad_[i] = static_cast<float>(extent);
    }
  }
  });
  const int tiles_x = (w + kTile - 1) / kTile, tiles_y = (h + kTile - 1) / kTile;
  tile_begin_.reserve(static_cast<std::size_t>(tiles_x) * tiles_y + 1);
  tile_begin_.push_back(0);
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      for (int r = ty * kTile; r < std::min(h, (ty + 1) * kTile); ++r) {
        for (int c = tx * kTile; c < std::min(w, (tx + 1) * kTile); ++c) {
          const int i = r * w + c;
          if (has_ray_[i]) tile_pixels_.push_back(i);
        }
      }
      tile_begin_.push_back(static_cast<int>(tile_pixels_.size()));
    }
  }
  packed_begin_.assign(1, 0);
  for (int t = 0; t < num_tiles(); ++t) {
    const int count = tile_begin_[t + 1] - tile_begin_[t];
    packed_begin_.push_back(packed_begin_.back() + (count + 15) / 16 * 16);
  }
  const std::size_t m = static_cast<std::size_t>(packed_begin_.back());
  packed_x_.resize(m);
  packed_y_.resize(m);
  packed_z_.resize(m);
  packed_angle_.resize(m);
  for (int t = 0; t < num_tiles(); ++t) {
    const auto pixels = tile_pixels(t);
    for (int k = packed_begin_[t]; k < packed_begin_[t + 1]; ++k) {
      const int local = std::min(k - packed_begin_[t], static_cast<int>(pixels.size()) - 1);
      const int i = pixels.empty() ? 0 : pixels[local];
      packed_x_[k] = rays_C_[i].x();
      packed_y_[k] = rays_C_[i].y();
      packed_z_[k] = rays_C_[i].z();
      packed_angle_[k] = pixel_angle_rad_[i];
    }
  }
  ray_x_.resize(n);
  ray_y_.resize(n);
  ray_z_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    ray_x_[i] = rays_C_[i].x();
    ray_y_[i] = rays_C_[i].y();
    ray_z_[i] = rays_C_[i].z();
    if (!has_ray_[i]) no_ray_pixels_.push_back(static_cast<int>(i));
  }
}

/// What the renderer keeps per scene: decoded textures and, per triangle, what
/// shading needs (unit normal, Lambert factor, texture coordinates, footprint
/// scale), so that a hit costs table look-ups rather than geometry.
struct Renderer::Shading {
  struct TriangleShading {
    /// Texture coordinates at vertex 0 and their change along the edges to
    /// vertices 1 and 2 (Embree's barycentrics u, v): tile units for a
    /// procedural material, image (s, t) for an image texture.
    float s0 = 0.0f, t0 = 0.0f, ds1 = 0.0f, dt1 = 0.0f, ds2 = 0.0f, dt2 = 0.0f;
    float n_x = 0.0f, n_y = 0.0f, n_z = 1.0f;  ///< Unit geometric normal, world frame.
    float lambert = 1.0f;       ///< ambient + (1 - ambient) |n . l| (the light is fixed).
    float texels_per_m = 0.0f;  ///< Level-0 texels per metre on the surface.
  };
  struct MeshShading {
    const MipTexture* grey = nullptr;   ///< Procedural tile (one channel), or null.
    const MipTexture* image = nullptr;  ///< Image texture, or null.
    bool textured = false;              ///< The material is not textureless.
    Eigen::Vector3f albedo_bgr{0.7f, 0.7f, 0.7f};
    std::vector<TriangleShading> triangles;
  };
  std::vector<std::unique_ptr<MipTexture>> images;
  std::vector<std::unique_ptr<ProceduralTile>> tiles;
  std::vector<MeshShading> meshes;
};

Renderer::Renderer(const Scene& scene, const vision::CameraRig& rig, const RenderOptions& options)
    : scene_(&scene),
      options_(options),
      rays_(std::make_unique<RayTable>(rig)),
      shading_(std::make_unique<Shading>()) {
  Shading& sh = *shading_;
  std::map<const cv::Mat*, const MipTexture*> image_of;
  std::map<std::pair<double, std::uint32_t>, const ProceduralTile*> tile_of;
  // Per material: the texture (if any) and the scale from surface units to texels.
  struct MaterialTexture {
    const MipTexture* image = nullptr;
    const ProceduralTile* tile = nullptr;
  };
  const auto& materials = scene.materials();
  std::vector<MaterialTexture> texture_of(materials.size());
  for (std::size_t m = 0; m < materials.size(); ++m) {
    const Material& mat = materials[m];
    if (mat.textureless) continue;
    if (mat.texture && !mat.texture->empty()) {
      auto it = image_of.find(mat.texture.get());
      if (it == image_of.end()) {
        sh.images.push_back(std::make_unique<MipTexture>(*mat.texture));
        it = image_of.emplace(mat.texture.get(), sh.images.back().get()).first;
      }
      texture_of[m].image = it->second;
    } else if (mat.procedural.enabled) {
      const auto key = std::make_pair(mat.procedural.feature_size_m, mat.procedural.seed);
      auto it = tile_of.find(key);
      if (it == tile_of.end()) {
        try {
          sh.tiles.push_back(std::make_unique<ProceduralTile>(mat.procedural));
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument("material '" + mat.name + "': " + e.what());
        }
        it = tile_of.emplace(key, sh.tiles.back().get()).first;
      }
      texture_of[m].tile = it->second;
    }
  }
  const Eigen::Vector3f light = options_.light_dir_W.normalized();
  const auto& meshes = scene.meshes();
  sh.meshes.resize(meshes.size());
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const Mesh& mesh = meshes[k];
    Shading::MeshShading& mh = sh.meshes[k];
    MaterialTexture tex;
    if (mesh.material >= 0 && static_cast<std::size_t>(mesh.material) < materials.size()) {
      const Material& mat = materials[mesh.material];
      mh.albedo_bgr = {mat.albedo_rgb.z(), mat.albedo_rgb.y(), mat.albedo_rgb.x()};
      mh.textured = !mat.textureless;
      tex = texture_of[mesh.material];
    }
    mh.image = tex.image;
    mh.grey = tex.tile ? &tex.tile->texture() : nullptr;
    // Texture units per surface unit, and texels per texture unit.
    const float unit_scale = tex.tile ? static_cast<float>(1.0 / tex.tile->period_m()) : 1.0f;
    const float texels_per_unit =
        tex.tile ? static_cast<float>(ProceduralTile::kResolution)
        : tex.image
            ? std::sqrt(static_cast<float>(tex.image->width()) * static_cast<float>(tex.image->height()))
            : 0.0f;
    const bool has_uvs = mesh.uvs.size() == mesh.positions_W.size() && !mesh.uvs.empty();
    mh.triangles.resize(mesh.triangles.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Eigen::Vector3i& tri = mesh.triangles[t];
      Shading::TriangleShading& ts = mh.triangles[t];
      const Eigen::Vector3f& p0 = mesh.positions_W[tri[0]];
      const Eigen::Vector3f e1 = mesh.positions_W[tri[1]] - p0;
      const Eigen::Vector3f e2 = mesh.positions_W[tri[2]] - p0;
      const Eigen::Vector3f cross = e1.cross(e2);
      const float area_w = cross.norm();
      const Eigen::Vector3f n = area_w > 0.0f ? Eigen::Vector3f(cross / area_w) : Eigen::Vector3f::UnitZ();
      ts.n_x = n.x();
      ts.n_y = n.y();
      ts.n_z = n.z();
      ts.lambert = options_.ambient + (1.0f - options_.ambient) * std::abs(n.dot(light));
      // Surface coordinates of the three vertices: the mesh's uvs, or a planar
      // projection along the dominant normal axis in metres (linear, so the
      // barycentric interpolation of the vertices' values is exact).
      Eigen::Vector2f uv[3];
      float uv_per_m = 1.0f;
      if (has_uvs) {
        for (int v = 0; v < 3; ++v) uv[v] = mesh.uvs[tri[v]];
        const Eigen::Vector2f f1 = uv[1] - uv[0], f2 = uv[2] - uv[0];
        const float area_uv = std::abs(f1.x() * f2.y() - f1.y() * f2.x());
        uv_per_m = area_w > 0.0f ? std::sqrt(area_uv / area_w) : 0.0f;
      } else {
        const Eigen::Vector3f an = n.cwiseAbs();
        for (int v = 0; v < 3; ++v) {
          const Eigen::Vector3f& p = mesh.positions_W[tri[v]];
          if (an.z() >= an.x() && an.z() >= an.y()) uv[v] = {p.x(), p.y()};
          else if (an.x() >= an.y()) uv[v] = {p.y(), p.z()};
          else uv[v] = {p.x(), p.z()};
        }
      }
      for (int v = 0; v < 3; ++v) uv[v] *= unit_scale;
      ts.s0 = uv[0].x();
      ts.t0 = uv[0].y();
      ts.ds1 = uv[1].x() - uv[0].x();
      ts.dt1 = uv[1].y() - uv[0].y();
      ts.ds2 = uv[2].x() - uv[0].x();
      ts.dt2 = uv[2].y() - uv[0].y();
      ts.texels_per_m = uv_per_m * unit_scale * texels_per_unit;
    }
  }
}

Renderer::Renderer(Renderer&&) noexcept = default;
Renderer::~Renderer() = default;

namespace {

void CheckPose(const Eigen::Isometry3d& X_WB) {
  if (!X_WB.matrix().allFinite()) {
    throw std::invalid_argument("render: body pose is not finite (NaN or inf in X_WB)");
  }
}

/// Casts every tile's rays from X_WB as 16-wide packets and calls
/// shade(pixels, n, rays, hits, pixel_angles) per packet (n <= 16 lanes).
template <typename Shade>
void TraceTiles(const Scene& scene, const RayTable& rays, const Eigen::Isometry3d& X_WB,
                const Shade& shade) {
  const Eigen::Matrix3f R = (X_WB.linear() * rays.rig().R_BC).cast<float>();
  const Eigen::Vector3f p_WC = X_WB.translation().cast<float>();
  const float* rx = rays.packed_ray_x();
  const float* ry = rays.packed_ray_y();
  const float* rz = rays.packed_ray_z();
  const float* angle = rays.packed_pixel_angle();
  tbb::parallel_for(tbb::blocked_range<int>(0, rays.num_tiles()), [&](const tbb::blocked_range<int>& range) {
    RayPacket16 packet;
    HitPacket16 hits;
    for (int tile = range.begin(); tile != range.end(); ++tile) {
      const auto pixels = rays.tile_pixels(tile);
      const int count = static_cast<int>(pixels.size());
      for (int start = 0; start < count; start += 16) {
        const int n = std::min(16, count - start);
        const int o = rays.packed_begin(tile) + start;
        for (int k = 0; k < 16; ++k) {  // All 16 lanes (padded): vectorised.
          const float x = rx[o + k], y = ry[o + k], z = rz[o + k];
          packet.dir_x[k] = R(0, 0) * x + R(0, 1) * y + R(0, 2) * z;
          packet.dir_y[k] = R(1, 0) * x + R(1, 1) * y + R(1, 2) * z;
          packet.dir_z[k] = R(2, 0) * x + R(2, 1) * y + R(2, 2) * z;
        }
        scene.IntersectPacket(p_WC, packet, n, hits);
        shade(pixels.data() + start, n, packet, hits, angle + o);
      }
    }
  });
}

inline std::uint8_t ToByte(float v) {
  return static_cast<std::uint8_t>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
}

}  // namespace

RenderedFrame Renderer::Render(const Eigen::Isometry3d& X_WB) const {
  RenderedFrame f;
  Render(X_WB, f);
  return f;
}

void Renderer::Render(const Eigen::Isometry3d& X_WB, RenderedFrame& f) const {
  CheckPose(X_WB);
  const int w = rays_->width(), h = rays_->height();
  f.bgr.create(h, w, CV_8UC3);
  f.grey.create(h, w, CV_8UC1);
  f.depth_m.create(h, w, CV_32FC1);
  f.textured.create(h, w, CV_8UC1);
  std::uint8_t* bgr = f.bgr.ptr<std::uint8_t>();
  std::uint8_t* grey = f.grey.ptr<std::uint8_t>();
  float* depth = f.depth_m.ptr<float>();
  std::uint8_t* textured = f.textured.ptr<std::uint8_t>();
  for (const int i : rays_->no_ray_pixels()) {
    bgr[3 * static_cast<std::size_t>(i)] = bgr[3 * static_cast<std::size_t>(i) + 1] =
        bgr[3 * static_cast<std::size_t>(i) + 2] = 0;
    grey[i] = 0;
    depth[i] = kInf;
    textured[i] = 0;
  }
  const Shading& sh = *shading_;
  const bool filter = options_.filter_textures;
  const std::uint8_t sky = ToByte(options_.sky_grey);

  TraceTiles(*scene_, *rays_, X_WB, [&](const int* pixels, int n, const RayPacket16& rays,
                                        const HitPacket16& hits, const float* pixel_angle) {
    // Pass 1: per lane, the triangle's shading record and the texture lookup.
    alignas(64) float s[16], t[16], footprint[16], sample[16];
    const Shading::TriangleShading* tri[16];
    const Shading::MeshShading* mesh[16];
    for (int k = 0; k < n; ++k) {
      const int i = pixels[k];
      depth[i] = hits.range_m[k];
      if (hits.mesh[k] == HitPacket16::kNoHit) {
        mesh[k] = nullptr;
        continue;
      }
      const Shading::MeshShading& mh = sh.meshes[hits.mesh[k]];
      const Shading::TriangleShading& ts = mh.triangles[hits.triangle[k]];
      mesh[k] = &mh;
      tri[k] = &ts;
      const float b1 = hits.bary_u[k], b2 = hits.bary_v[k];
      s[k] = ts.s0 + b1 * ts.ds1 + b2 * ts.ds2;
      t[k] = ts.t0 + b1 * ts.dt1 + b2 * ts.dt2;
      const float cos_inc = std::max(
          kMinCosIncidence, std::abs(ts.n_x * rays.dir_x[k] + ts.n_y * rays.dir_y[k] + ts.n_z * rays.dir_z[k]));
      footprint[k] = filter ? hits.range_m[k] * pixel_angle[k] / cos_inc * ts.texels_per_m : 0.0f;
    }
    // Pass 2: grey tiles sampled in runs of lanes on the same tile (a packet
    // is 16 neighbouring pixels, usually on one wall).
    for (int k = 0; k < n;) {
      const MipTexture* tex = mesh[k] ? mesh[k]->grey : nullptr;
      int end = k + 1;
      while (end < n && (mesh[end] ? mesh[end]->grey : nullptr) == tex) ++end;
      if (tex) tex->SampleGrey(s + k, t + k, footprint + k, end - k, sample + k);
      k = end;
    }
    // Pass 3: colour and bytes.
    for (int k = 0; k < n; ++k) {
      const int i = pixels[k];
      std::uint8_t* px = bgr + 3 * static_cast<std::size_t>(i);
      if (!mesh[k]) {
        px[0] = px[1] = px[2] = grey[i] = sky;
        textured[i] = 0;
        continue;
      }
      const Shading::MeshShading& mh = *mesh[k];
      textured[i] = mh.textured ? 255 : 0;
      Eigen::Vector3f colour;
      if (mh.grey) {
        colour = mh.albedo_bgr * (sample[k] * tri[k]->lambert);
      } else if (mh.image) {
        colour = mh.image->Sample(s[k], t[k], footprint[k]) * tri[k]->lambert;
      } else {
        colour = mh.albedo_bgr * tri[k]->lambert;
      }
      px[0] = ToByte(colour[0]);
      px[1] = ToByte(colour[1]);
      px[2] = ToByte(colour[2]);
      grey[i] = ToByte(0.114f * colour[0] + 0.587f * colour[1] + 0.299f * colour[2]);
    }
  });
}

cv::Mat Renderer::RenderDepth(const Eigen::Isometry3d& X_WB) const {
  cv::Mat depth;
  RenderDepth(X_WB, depth);
  return depth;
}

void Renderer::RenderDepth(const Eigen::Isometry3d& X_WB, cv::Mat& depth_m) const {
  CheckPose(X_WB);
  depth_m.create(rays_->height(), rays_->width(), CV_32FC1);
  float* d = depth_m.ptr<float>();
  for (const int i : rays_->no_ray_pixels()) d[i] = kInf;
  TraceTiles(*scene_, *rays_, X_WB, [&](const int* pixels, int n, const RayPacket16&,
                                        const HitPacket16& hits, const float*) {
    for (int k = 0; k < n; ++k) d[pixels[k]] = hits.range_m[k];
  });
}

Eigen::Isometry3d BodyPose(const Eigen::Vector3d& p_WB, double yaw_rad, double pitch_rad,
                           double roll_rad) {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.linear() = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-pitch_rad, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  X_WB.translation() = p_WB;
  return X_WB;
}

}  // namespace wallflow::render
