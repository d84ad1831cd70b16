#include "render/shading.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>

namespace wallflow::render::detail {
namespace {

/// A material's texture, if any: a decoded image or a baked procedural tile.
struct MaterialTexture {
  const MipTexture* image = nullptr;
  const ProceduralTile* tile = nullptr;
};

/// Each material's texture, decoding every distinct image and baking every
/// distinct procedural tile once (into sh.images, sh.tiles).
std::vector<MaterialTexture> DecodeTextures(const std::vector<Material>& materials, ShadingTables& sh) {
  std::map<const cv::Mat*, const MipTexture*> image_of;
  std::map<std::pair<double, std::uint32_t>, const ProceduralTile*> tile_of;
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
  return texture_of;
}

/// Texture coordinates (texture units, repeating with period 1) that the
/// kernels can wrap: their integer part must fit the int32 the kernels floor
/// into, and beyond 2^22 a float has no fractional part left to sample.
/// Vertex 0's coordinates beyond that are reduced modulo 1 (in double), and
/// a triangle spanning more than that many periods (or non-finite ones, from a
/// hostile file) is sampled at vertex 0 only. Scenes within range keep their
/// coordinates, bit for bit.
constexpr float kMaxTexCoord = 4194304.0f;  // 2^22

void KeepTexCoordsInRange(Eigen::Vector2f uv[3]) {
  for (int c = 0; c < 2; ++c) {
    const float span = std::max(std::abs(uv[1][c] - uv[0][c]), std::abs(uv[2][c] - uv[0][c]));
    if (!std::isfinite(uv[0][c])) uv[0][c] = 0.0f;
    if (!(span <= kMaxTexCoord)) {
      uv[1][c] = uv[2][c] = uv[0][c];
    }
    if (std::abs(uv[0][c]) + span > kMaxTexCoord) {
      const double shift = std::floor(static_cast<double>(uv[0][c]));
      for (int v = 0; v < 3; ++v) uv[v][c] = static_cast<float>(uv[v][c] - shift);
    }
  }
}

/// The index of `texture` in `list`, appended if new; 0 for none.
std::uint16_t TextureIndex(std::vector<const MipTexture*>& list, const MipTexture* texture) {
  if (!texture) return std::uint16_t{0};
  auto it = std::find(list.begin(), list.end(), texture);
  if (it == list.end()) {
    if (list.size() > 0xFFFF) throw std::invalid_argument("render: more than 65535 textures");
    it = list.insert(list.end(), texture);
  }
  return static_cast<std::uint16_t>(it - list.begin());
}

/// One triangle's record from its mesh's (`base`): the unit normal and Lambert
/// factor under `light`, texture coordinates and their scale.
ShadingRecord TriangleRecord(const Mesh& mesh, const Eigen::Vector3i& tri, const ShadingRecord& base,
                             const Eigen::Vector3f& light, float ambient, float unit_scale,
                             float texels_per_unit) {
  const bool has_uvs = mesh.uvs.size() == mesh.positions_W.size() && !mesh.uvs.empty();
  ShadingRecord ts = base;
  const Eigen::Vector3f& p0 = mesh.positions_W[tri[0]];
  const Eigen::Vector3f e1 = mesh.positions_W[tri[1]] - p0;
  const Eigen::Vector3f e2 = mesh.positions_W[tri[2]] - p0;
  const Eigen::Vector3f cross = e1.cross(e2);
  const float area_w = cross.norm();
  const Eigen::Vector3f n = area_w > 0.0f ? Eigen::Vector3f(cross / area_w) : Eigen::Vector3f::UnitZ();
  ts.n_x = n.x();
  ts.n_y = n.y();
  ts.n_z = n.z();
  ts.lambert = ambient + (1.0f - ambient) * std::abs(n.dot(light));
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
  KeepTexCoordsInRange(uv);
  ts.s0 = uv[0].x();
  ts.t0 = uv[0].y();
  ts.ds1 = uv[1].x() - uv[0].x();
  ts.dt1 = uv[1].y() - uv[0].y();
  ts.ds2 = uv[2].x() - uv[0].x();
  ts.dt2 = uv[2].y() - uv[0].y();
  ts.texels_per_m = uv_per_m * unit_scale * texels_per_unit;
  if (!(ts.texels_per_m <= 1e30f)) ts.texels_per_m = ts.texels_per_m > 0.0f ? 1e30f : 0.0f;
  return ts;
}

}  // namespace

ShadingTables::ShadingTables(const Scene& scene, const RenderOptions& options) {
  const auto& materials = scene.materials();
  const std::vector<MaterialTexture> texture_of = DecodeTextures(materials, *this);
  const Eigen::Vector3f light = options.light_dir_W.normalized();
  const auto& meshes = scene.meshes();
  first_record.resize(meshes.size());
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const Mesh& mesh = meshes[k];
    ShadingRecord base;  // The mesh's material, shared by its triangles.
    MaterialTexture tex;
    if (mesh.material >= 0 && static_cast<std::size_t>(mesh.material) < materials.size()) {
      const Material& mat = materials[mesh.material];
      base.albedo_b = mat.albedo_rgb.z();
      base.albedo_g = mat.albedo_rgb.y();
      base.albedo_r = mat.albedo_rgb.x();
      base.textured = mat.textureless ? 0 : 255;
      tex = texture_of[mesh.material];
    }
    base.image = TextureIndex(image_textures, tex.image);
    base.grey = TextureIndex(grey_textures, tex.tile ? &tex.tile->texture() : nullptr);
    // Texture units per surface unit, and texels per texture unit.
    const float unit_scale = tex.tile ? static_cast<float>(1.0 / tex.tile->period_m()) : 1.0f;
    const float texels_per_unit =
        tex.tile ? static_cast<float>(ProceduralTile::kResolution)
        : tex.image
            ? std::sqrt(static_cast<float>(tex.image->width()) * static_cast<float>(tex.image->height()))
            : 0.0f;
    first_record[k] = static_cast<unsigned>(records.size());
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      records.push_back(TriangleRecord(mesh, tri, base, light, options.ambient, unit_scale, texels_per_unit));
    }
  }
  // The sky: colour = sky grey x 1 x 1, zero texture coordinates and footprint.
  ShadingRecord sky;
  sky.albedo_b = sky.albedo_g = sky.albedo_r = options.sky_grey;
  sky_record = static_cast<unsigned>(records.size());
  records.push_back(sky);
  for (std::size_t k = 1; k < grey_textures.size(); ++k) {
    grey_padded.push_back(PaddedGrey(grey_textures[k]->grey_levels()));
    padded_ok = padded_ok && grey_padded.back().num_levels > 0;
  }
}

}  // namespace wallflow::render::detail
