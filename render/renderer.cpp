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
}

/// What the renderer keeps per scene: decoded textures and per-triangle scales.
struct Renderer::Shading {
  enum class Kind { kFlat, kImage, kProcedural };
  struct MaterialShading {
    Kind kind = Kind::kFlat;
    Eigen::Vector3f albedo_bgr{0.7f, 0.7f, 0.7f};
    bool textured = false;
    const MipTexture* image = nullptr;
    float image_size_texels = 1.0f;  ///< sqrt(W H): texels per unit of uv.
    const ProceduralTile* tile = nullptr;
  };
  struct MeshShading {
    const MaterialShading* material = nullptr;
    bool has_uvs = false;
    /// Per triangle: uv units per metre on the surface (sqrt of the area ratio).
    std::vector<float> uv_per_m;
  };
  std::vector<std::unique_ptr<MipTexture>> images;
  std::vector<std::unique_ptr<ProceduralTile>> tiles;
  std::vector<MaterialShading> materials;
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
  const auto& materials = scene.materials();
  sh.materials.resize(materials.size());
  for (std::size_t m = 0; m < materials.size(); ++m) {
    const Material& mat = materials[m];
    Shading::MaterialShading& ms = sh.materials[m];
    ms.albedo_bgr = {mat.albedo_rgb.z(), mat.albedo_rgb.y(), mat.albedo_rgb.x()};
    ms.textured = !mat.textureless;
    if (mat.textureless) continue;
    if (mat.texture && !mat.texture->empty()) {
      auto it = image_of.find(mat.texture.get());
      if (it == image_of.end()) {
        sh.images.push_back(std::make_unique<MipTexture>(*mat.texture));
        it = image_of.emplace(mat.texture.get(), sh.images.back().get()).first;
      }
      ms.kind = Shading::Kind::kImage;
      ms.image = it->second;
      ms.image_size_texels =
          std::sqrt(static_cast<float>(ms.image->width()) * static_cast<float>(ms.image->height()));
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
      ms.kind = Shading::Kind::kProcedural;
      ms.tile = it->second;
    }
  }
  const auto& meshes = scene.meshes();
  sh.meshes.resize(meshes.size());
  static const Shading::MaterialShading kDefault;
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const Mesh& mesh = meshes[k];
    Shading::MeshShading& mh = sh.meshes[k];
    mh.material = (mesh.material >= 0 && static_cast<std::size_t>(mesh.material) < sh.materials.size())
                      ? &sh.materials[mesh.material]
                      : &kDefault;
    mh.has_uvs = mesh.uvs.size() == mesh.positions_W.size() && !mesh.uvs.empty();
    if (!mh.has_uvs) continue;
    mh.uv_per_m.resize(mesh.triangles.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Eigen::Vector3i& tri = mesh.triangles[t];
      const Eigen::Vector3f e1 = mesh.positions_W[tri[1]] - mesh.positions_W[tri[0]];
      const Eigen::Vector3f e2 = mesh.positions_W[tri[2]] - mesh.positions_W[tri[0]];
      const Eigen::Vector2f f1 = mesh.uvs[tri[1]] - mesh.uvs[tri[0]];
      const Eigen::Vector2f f2 = mesh.uvs[tri[2]] - mesh.uvs[tri[0]];
      const float area_w = e1.cross(e2).norm();
      const float area_uv = std::abs(f1.x() * f2.y() - f1.y() * f2.x());
      mh.uv_per_m[t] = area_w > 0.0f ? std::sqrt(area_uv / area_w) : 0.0f;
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

/// Casts every tile's rays from X_WB and calls shade(pixel, dir_W, hit) per pixel.
template <typename Shade>
void TraceTiles(const Scene& scene, const RayTable& rays, const Eigen::Isometry3d& X_WB,
                const Shade& shade) {
  const Eigen::Matrix3f R_WC = (X_WB.linear() * rays.rig().R_BC).cast<float>();
  const Eigen::Vector3f p_WC = X_WB.translation().cast<float>();
  tbb::parallel_for(tbb::blocked_range<int>(0, rays.num_tiles()), [&](const tbb::blocked_range<int>& range) {
    constexpr int kMax = RayTable::kTile * RayTable::kTile;
    std::array<Eigen::Vector3f, kMax> origins, dirs;
    std::array<std::optional<Hit>, kMax> hits;
    for (int tile = range.begin(); tile != range.end(); ++tile) {
      const auto pixels = rays.tile_pixels(tile);
      const std::size_t n = pixels.size();
      for (std::size_t k = 0; k < n; ++k) {
        origins[k] = p_WC;
        dirs[k] = R_WC * rays.ray_C(pixels[k]);
      }
      scene.IntersectMany({origins.data(), n}, {dirs.data(), n}, {hits.data(), n});
      for (std::size_t k = 0; k < n; ++k) shade(pixels[k], dirs[k], hits[k]);
    }
  });
}

}  // namespace

RenderedFrame Renderer::Render(const Eigen::Isometry3d& X_WB) const {
  CheckPose(X_WB);
  const int w = rays_->width(), h = rays_->height();
  RenderedFrame f;
  f.bgr = cv::Mat::zeros(h, w, CV_8UC3);
  f.grey = cv::Mat::zeros(h, w, CV_8UC1);
  f.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(kInf));
  f.textured = cv::Mat::zeros(h, w, CV_8UC1);
  std::uint8_t* bgr = f.bgr.ptr<std::uint8_t>();
  std::uint8_t* grey = f.grey.ptr<std::uint8_t>();
  float* depth = f.depth_m.ptr<float>();
  std::uint8_t* textured = f.textured.ptr<std::uint8_t>();
  const Eigen::Vector3f p_WC = X_WB.translation().cast<float>();
  const Shading& sh = *shading_;
  const auto& meshes = scene_->meshes();
  const Eigen::Vector3f light = options_.light_dir_W.normalized();
  const float ambient = options_.ambient, diffuse = 1.0f - options_.ambient;
  const bool filter = options_.filter_textures;
  const float sky = options_.sky_grey;

  auto to_byte = [](float v) {
    return static_cast<std::uint8_t>(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
  };
  TraceTiles(*scene_, *rays_, X_WB, [&](int i, const Eigen::Vector3f& dir_W, const std::optional<Hit>& hit) {
    Eigen::Vector3f colour;
    if (!hit) {
      colour.setConstant(sky);
    } else {
      depth[i] = hit->range_m;
      const Shading::MeshShading& mh = sh.meshes[hit->mesh];
      const Shading::MaterialShading& ms = *mh.material;
      textured[i] = ms.textured ? 255 : 0;
      const float nn = hit->normal_W.norm();
      const Eigen::Vector3f n = nn > 0.0f ? Eigen::Vector3f(hit->normal_W / nn) : Eigen::Vector3f::UnitZ();
      const float lambert = ambient + diffuse * std::abs(n.dot(light));
      Eigen::Vector3f surface = ms.albedo_bgr;
      if (ms.kind != Shading::Kind::kFlat) {
        const float cos_inc = std::max(kMinCosIncidence, std::abs(n.dot(dir_W)));
        const float footprint_m = filter ? hit->range_m * rays_->pixel_angle_rad(i) / cos_inc : 0.0f;
        const Mesh& mesh = meshes[hit->mesh];
        Eigen::Vector2f uv;
        float uv_per_m = 1.0f;
        if (mh.has_uvs) {
          const Eigen::Vector3i& tri = mesh.triangles[hit->triangle];
          const float b1 = hit->bary_u, b2 = hit->bary_v, b0 = 1.0f - b1 - b2;
          uv = b0 * mesh.uvs[tri[0]] + b1 * mesh.uvs[tri[1]] + b2 * mesh.uvs[tri[2]];
          uv_per_m = mh.uv_per_m[hit->triangle];
        } else {
          // Planar projection along the dominant normal axis, in metres.
          const Eigen::Vector3f p = p_WC + hit->range_m * dir_W;
          const Eigen::Vector3f an = n.cwiseAbs();
          if (an.z() >= an.x() && an.z() >= an.y()) uv = {p.x(), p.y()};
          else if (an.x() >= an.y()) uv = {p.y(), p.z()};
          else uv = {p.x(), p.z()};
        }
        if (ms.kind == Shading::Kind::kImage) {
          surface = ms.image->Sample(uv.x(), uv.y(), footprint_m * uv_per_m * ms.image_size_texels);
        } else {
          surface = ms.albedo_bgr.cwiseProduct(ms.tile->Sample(uv.x(), uv.y(), footprint_m * uv_per_m));
        }
      }
      colour = surface * lambert;
    }
    std::uint8_t* px = bgr + 3 * static_cast<std::size_t>(i);
    px[0] = to_byte(colour[0]);
    px[1] = to_byte(colour[1]);
    px[2] = to_byte(colour[2]);
    grey[i] = to_byte(0.114f * colour[0] + 0.587f * colour[1] + 0.299f * colour[2]);
  });
  return f;
}

cv::Mat Renderer::RenderDepth(const Eigen::Isometry3d& X_WB) const {
  CheckPose(X_WB);
  cv::Mat depth(rays_->height(), rays_->width(), CV_32FC1, cv::Scalar(kInf));
  float* d = depth.ptr<float>();
  TraceTiles(*scene_, *rays_, X_WB, [&](int i, const Eigen::Vector3f&, const std::optional<Hit>& hit) {
    if (hit) d[i] = hit->range_m;
  });
  return depth;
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
