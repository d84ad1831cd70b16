// WriteWorldFiles: OBJ + MTL + PNG + a YAML scene (gen_export.h).

#include "worlds/gen_export.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

/// The meshes whose material's textureless flag equals `textureless` as one
/// OBJ (one `o`/`usemtl` group per mesh) and its MTL.
void WriteObj(const World& w, bool textureless, const fs::path& dir, const std::string& stem) {
  std::ostringstream obj, mtl;
  obj << "# " << w.name << (textureless ? " (textureless surfaces)" : "") << ", Z up, metres\n";
  obj << "mtllib " << stem << ".mtl\n";
  std::vector<bool> used(w.materials.size(), false);
  std::size_t base = 1;  // OBJ indices are 1-based and global
  for (const render::Mesh& m : w.meshes) {
    const render::Material& mat = w.materials[static_cast<std::size_t>(m.material)];
    if (mat.textureless != textureless) continue;
    used[static_cast<std::size_t>(m.material)] = true;
    const bool uv = m.uvs.size() == m.positions_W.size() && !m.uvs.empty();
    obj << "o " << m.name << "\nusemtl m" << m.material << "\n";
    for (const auto& p : m.positions_W)
      obj << "v " << Num(p.x()) << ' ' << Num(p.y()) << ' ' << Num(p.z()) << '\n';
    if (uv) {
      for (const auto& t : m.uvs) obj << "vt " << Num(t.x()) << ' ' << Num(t.y()) << '\n';
    }
    for (const auto& t : m.triangles) {
      obj << 'f';
      for (int k = 0; k < 3; ++k) {
        const std::size_t i = base + static_cast<std::size_t>(t[k]);
        obj << ' ' << i;
        if (uv) obj << '/' << i;
      }
      obj << '\n';
    }
    base += m.positions_W.size();
  }
  for (std::size_t k = 0; k < w.materials.size(); ++k) {
    if (!used[k]) continue;
    const render::Material& mat = w.materials[k];
    mtl << "# " << mat.name << "\nnewmtl m" << k << "\nKd " << Num(mat.albedo_rgb.x()) << ' '
        << Num(mat.albedo_rgb.y()) << ' ' << Num(mat.albedo_rgb.z()) << '\n';
    if (mat.texture && !mat.texture->empty()) {
      const std::string png = "textures/" + std::to_string(k) + ".png";
      if (!cv::imwrite((dir / png).string(), *mat.texture)) {
        throw std::runtime_error((dir / png).string() + ": cannot write");
      }
      mtl << "map_Kd " << png << '\n';
    }
  }
  WriteText(dir / (stem + ".obj"), obj.str());
  WriteText(dir / (stem + ".mtl"), mtl.str());
}

}  // namespace

void WriteWorldFiles(const World& w, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir / "textures", ec);
  if (ec)
    throw std::runtime_error((dir / "textures").string() + ": cannot create: " + ec.message());
  bool any_flat = false;
  for (const auto& m : w.meshes)
    any_flat = any_flat || w.materials[static_cast<std::size_t>(m.material)].textureless;
  WriteObj(w, false, dir, "world");
  if (any_flat) WriteObj(w, true, dir, "textureless");
  std::ostringstream y;
  y << "# " << w.name << ": the generated world as files (wallflow worlds); docs/worlds.md\n"
    << "name: \"" << w.name << "\"\n"
    << "is_3d: " << (w.is_3d ? "true" : "false") << '\n'
    << "start: {position: [" << Num(w.start.p_WB.x()) << ", " << Num(w.start.p_WB.y()) << ", "
    << Num(w.start.p_WB.z())
    << "], yaw_deg: " << Num(w.start.yaw_rad * 180.0 / 3.14159265358979323846) << "}\n"
    << "meshes:\n  - name: textured\n    file: world.obj\n    up_axis: z\n";
  if (any_flat) {
    y << "  - name: textureless\n    file: textureless.obj\n    up_axis: z\n"
      << "    material: {textureless: true}\n";
  }
  WriteText(dir / "world.yaml", y.str());
}

}  // namespace wallflow::worlds
