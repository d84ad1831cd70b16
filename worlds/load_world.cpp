// LoadWorld: built-in names, mesh files (assimp) and YAML scenes. The YAML
// schema is documented in docs/worlds.md; data/worlds/ holds examples.

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>

#include "control/frames.h"
#include "render/texture.h"
#include "worlds/limits.h"
#include "worlds/gen_worlds.h"
#include "worlds/mesh_file.h"
#include "worlds/primitives.h"
#include "worlds/world.h"

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;

constexpr double kDefaultFeature_m = 0.5;
constexpr std::uint32_t kDefaultSeed = 1000;

/// Texture images a scene names, decoded once however many entries use them.
using TextureCache = std::map<std::string, render::Material>;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// Errors in a YAML scene: "file:line: message" (1-based line from yaml-cpp's Mark).
class YamlContext {
 public:
  explicit YamlContext(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void Fail(const YAML::Node& at, const std::string& msg) const {
    const YAML::Mark mark = at.Mark();
    // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "literal" + string&&.
    std::string where = file_;
    if (!mark.is_null()) where.append(":").append(std::to_string(mark.line + 1));
    throw std::runtime_error(where.append(": ").append(msg));
  }
  const std::string& file() const { return file_; }

  void CheckKeys(const YAML::Node& map, const std::string& what,
                 const std::set<std::string>& allowed) const {
    if (!map.IsMap()) Fail(map, what + " must be a map");
    for (const auto& kv : map) {
      const std::string key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        Fail(kv.first, "unknown key '" + key + "' in " + what + " (allowed: " + list + ")");
      }
    }
  }

  double Number(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) Fail(n, what + " must be a number");
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      Fail(n, what + " must be a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) Fail(n, what + " must be finite, got " + n.Scalar());
    return v;
  }

  bool Bool(const YAML::Node& n, const std::string& what) const {
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(n, what + " must be true or false");
    }
  }

  std::string String(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) Fail(n, what + " must be a string");
    return n.Scalar();
  }

  template <int N>
  Eigen::Matrix<double, N, 1> Vector(const YAML::Node& n, const std::string& what) const {
    if (!n.IsSequence() || n.size() != N) {
      Fail(n, what + " must be a list of " + std::to_string(N) + " numbers");
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) v[i] = Number(n[i], what + "[" + std::to_string(i) + "]");
    return v;
  }

  double Positive(const YAML::Node& n, const std::string& what) const {
    const double v = Number(n, what);
    if (!(v > 0.0)) Fail(n, what + " must be > 0, got " + n.Scalar());
    return v;
  }

 private:
  std::string file_;
};

/// translation [m], rotation_deg [rx, ry, rz] applied as R = Rz Ry Rx (roll
/// about x first, then pitch about y, then yaw about z, all about fixed axes),
/// scale s or [sx, sy, sz]: X_WF = T R S.
Eigen::Affine3d ParseTransform(const YamlContext& ctx, const YAML::Node& n) {
  Eigen::Affine3d X = Eigen::Affine3d::Identity();
  if (!n) return X;
  ctx.CheckKeys(n, "transform", {"translation", "rotation_deg", "scale"});
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), r = Eigen::Vector3d::Zero(),
                  s = Eigen::Vector3d::Ones();
  if (n["translation"]) t = ctx.Vector<3>(n["translation"], "translation");
  if (n["rotation_deg"]) r = ctx.Vector<3>(n["rotation_deg"], "rotation_deg") * (kPi / 180.0);
  if (const YAML::Node sn = n["scale"]) {
    s = sn.IsSequence() ? ctx.Vector<3>(sn, "scale")
                        : Eigen::Vector3d::Constant(ctx.Number(sn, "scale"));
    if (!(s.array() != 0.0).all()) ctx.Fail(sn, "scale must be non-zero");
  }
  X.translate(t);
  X.rotate(Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX()));
  X.scale(s);
  return X;
}

/// A box or a quad is convex, so it lies within the world's extent if its
/// corners (half-sizes `half` with the signs of each axis, placed by `X`) do:
/// checked before it is tessellated, which for a quad 4.6e5 m long took
/// seconds before the vertices were refused (fuzz_scene's slowest inputs).
void CheckCornersInExtent(const YamlContext& ctx, const YAML::Node& at, const char* shape,
                          const Eigen::Vector3d& half, const Eigen::Affine3d& X) {
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                 k & 4 ? half.z() : -half.z());
    const double extent = (X * corner).cwiseAbs().maxCoeff();
    if (!(extent <= kMaxWorldCoordinate_m)) {
      ctx.Fail(at, fmt::format("{} reaches {:g} m from the origin on an axis, beyond {:g} m "
                               "(kMaxWorldCoordinate_m; scale the scene down)",
                               shape, extent, kMaxWorldCoordinate_m));
    }
  }
}

/// Applies YAML material overrides (see docs/worlds.md) to `mat`.
void ApplyMaterialOverrides(const YamlContext& ctx, const YAML::Node& n, const fs::path& dir,
                            const LoadOptions& options, TextureCache& textures,
                            render::Material& mat) {
  ctx.CheckKeys(n, "material", {"name", "albedo", "textureless", "procedural", "texture"});
  if (n["name"]) mat.name = ctx.String(n["name"], "material name");
  if (const YAML::Node a = n["albedo"]) {
    const Eigen::Vector3d rgb = ctx.Vector<3>(a, "albedo");
    if ((rgb.array() < 0.0).any() || (rgb.array() > 1.0).any()) {
      ctx.Fail(a, "albedo components must lie in [0, 1]");
    }
    mat.albedo_rgb = rgb.cast<float>();
  }
  if (const YAML::Node p = n["procedural"]) {
    if (p.IsScalar()) {
      mat.procedural.enabled = ctx.Bool(p, "procedural");
    } else {
      ctx.CheckKeys(p, "procedural", {"feature_size_m", "seed"});
      mat.procedural.enabled = true;
      if (p["feature_size_m"]) {
        mat.procedural.feature_size_m = ctx.Number(p["feature_size_m"], "feature_size_m");
        try {
          CheckFeatureSize(mat.procedural.feature_size_m, "procedural");
        } catch (const std::runtime_error& err) {
          ctx.Fail(p["feature_size_m"], err.what());
        }
      }
      if (p["seed"]) {
        const double seed = ctx.Number(p["seed"], "seed");
        if (seed < 0 || seed > 4294967295.0 || seed != std::floor(seed)) {
          ctx.Fail(p["seed"], "seed must be an integer in [0, 2^32)");
        }
        mat.procedural.seed = static_cast<std::uint32_t>(seed);
      }
    }
    if (mat.procedural.enabled) {
      mat.texture.reset();
      mat.texture_source.clear();
      mat.textureless = false;
    }
  }
  if (const YAML::Node t = n["texture"]) {
    const fs::path file = (dir / ctx.String(t, "texture")).lexically_normal();
    try {
      auto cached = textures.find(file.string());
      if (cached == textures.end()) {
        cached = textures.emplace(file.string(), WithTextureFile({}, file.string())).first;
      }
      mat.texture = cached->second.texture;
      mat.texture_source = cached->second.texture_source;
      mat.textureless = false;
      mat.procedural.enabled = false;
    } catch (const std::runtime_error& e) {
      if (!options.allow_missing_textures) ctx.Fail(t, e.what());
      std::cerr << "warning: " << ctx.file() << ":" << t.Mark().line + 1 << ": " << e.what()
                << ": rendered flat\n";
      mat.texture.reset();
      mat.procedural.enabled = false;
    }
  }
  if (const YAML::Node tl = n["textureless"]) {
    mat.textureless = ctx.Bool(tl, "textureless");
    if (mat.textureless) {
      mat.texture.reset();
      mat.texture_source.clear();
      mat.procedural.enabled = false;
    }
  }
}

void TransformMeshes(std::vector<render::Mesh>& meshes, std::size_t first,
                     const Eigen::Affine3d& X) {
  for (std::size_t i = first; i < meshes.size(); ++i) {
    for (auto& p : meshes[i].positions_W) p = (X * p.cast<double>()).cast<float>();
  }
}

std::size_t CountTriangles(const World& w) {
  std::size_t n = 0;
  for (const auto& m : w.meshes) n += m.triangles.size();
  return n;
}

/// Entry i's primitives: UVs moved by a fraction of the default tile's period
/// (golden-ratio and sqrt(2) steps), so that shared textures differ per entry.
void OffsetUvs(std::vector<render::Mesh>& meshes, std::size_t first, std::size_t entry) {
  const double period_m = render::ProceduralTile::kFeaturesPerPeriod * kDefaultFeature_m;
  const auto frac = [](double x) { return x - std::floor(x); };
  const double k = static_cast<double>(entry);
  const Eigen::Vector2f offset(static_cast<float>(period_m * frac(k * 0.6180339887)),
                               static_cast<float>(period_m * frac(k * 0.4142135624)));
  for (std::size_t m = first; m < meshes.size(); ++m) {
    for (auto& uv : meshes[m].uvs) uv += offset;
  }
}

/// A start for worlds that do not name one: above the centre of the bounds, 1 m
/// over the lowest vertex (or at mid-height if the world is lower than 2 m).
StartPose DefaultStartPose(const std::vector<render::Mesh>& meshes) {
  Eigen::AlignedBox3d box;
  for (const auto& m : meshes) {
    for (const auto& p : m.positions_W) box.extend(p.cast<double>());
  }
  StartPose s;
  if (box.isEmpty()) return s;
  const Eigen::Vector3d c = box.center();
  const double z = box.sizes().z() >= 2.0 ? box.min().z() + 1.0 : c.z();
  s.p_WB = {c.x(), c.y(), z};
  return s;
}

World LoadYamlScene(const std::string& path, const LoadOptions& options) {
  const YamlContext ctx(path);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": scene file not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  if (!root.IsMap()) ctx.Fail(root, "a scene must be a map with a 'meshes' list");
  ctx.CheckKeys(root, "scene", {"name", "is_3d", "start", "meshes"});
  const fs::path dir = fs::path(path).parent_path();

  World w;
  w.name = root["name"] ? ctx.String(root["name"], "name") : path;
  if (root["is_3d"]) w.is_3d = ctx.Bool(root["is_3d"], "is_3d");
  const YAML::Node list = root["meshes"];
  if (!list || !list.IsSequence() || list.size() == 0) {
    ctx.Fail(list ? list : root, "'meshes' must be a non-empty list");
  }
  std::optional<StartPose> start_from_builtin;
  TextureCache textures;
  int shared_default = -1;  // The primitives' material when their entry overrides nothing.
  const std::set<std::string> shapes = {"file", "box", "quad", "wall", "builtin"};
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node e = list[i];
    const std::string what = "meshes[" + std::to_string(i) + "]";
    ThrowIfInterrupted(options, path);
    ctx.CheckKeys(e, what,
                  {"name", "file", "box", "quad", "wall", "builtin", "up_axis", "transform",
                   "material"});
    int n_shapes = 0;
    for (const auto& s : shapes) n_shapes += e[s] ? 1 : 0;
    if (n_shapes != 1) {
      ctx.Fail(e, what + " needs exactly one of file, box, quad, wall, builtin");
    }
    const std::string name = e["name"] ? ctx.String(e["name"], "name") : what;
    const Eigen::Affine3d X = ParseTransform(ctx, e["transform"]);
    const std::size_t first_mesh = w.meshes.size(), first_material = w.materials.size();
    if (e["up_axis"] && !e["file"]) ctx.Fail(e["up_axis"], "up_axis applies to file meshes only");

    // Primitives share one procedural texture (one baked tile for any number
    // of entries); each entry's UVs are offset within the tile's period so
    // that they look different, reproducibly. An entry that overrides its
    // material gets its own copy of the default to override.
    const auto default_material = [&] {
      if (!e["material"] && shared_default >= 0) return shared_default;
      w.materials.push_back(
          ProceduralMaterial(e["material"] ? name : "primitive", kDefaultSeed, kDefaultFeature_m));
      if (!e["material"]) shared_default = static_cast<int>(w.materials.size()) - 1;
      return static_cast<int>(w.materials.size()) - 1;
    };
    if (const YAML::Node f = e["file"]) {
      UpAxis up = UpAxis::kAuto;
      if (const YAML::Node u = e["up_axis"]) {
        const std::string a = Lower(ctx.String(u, "up_axis"));
        if (a == "y") {
          up = UpAxis::kY;
        } else if (a == "z") {
          up = UpAxis::kZ;
        } else if (a != "auto") {
          ctx.Fail(u, "up_axis must be auto, y or z, got '" + a + "'");
        }
      }
      const std::string file = (dir / ctx.String(f, "file")).lexically_normal().string();
      try {
        AppendMeshFile(file, Eigen::Affine3d::Identity(), up, options, w.meshes, w.materials);
      } catch (const std::runtime_error& err) {
        ctx.Fail(f, err.what());
      }
    } else if (const YAML::Node b = e["box"]) {
      ctx.CheckKeys(b, "box", {"size"});
      const Eigen::Vector3d size = ctx.Vector<3>(b["size"], "box size");
      if (!(size.array() > 0.0).all()) ctx.Fail(b["size"], "box size must be > 0");
      CheckCornersInExtent(ctx, b["size"], "box", size / 2.0, X);
      const int mat = default_material();
      w.meshes.push_back(MakeBox(name, size, Eigen::Isometry3d::Identity(), mat));
    } else if (const YAML::Node q = e["quad"]) {
      ctx.CheckKeys(q, "quad", {"size"});
      const Eigen::Vector2d size = ctx.Vector<2>(q["size"], "quad size");
      if (!(size.array() > 0.0).all()) ctx.Fail(q["size"], "quad size must be > 0");
      try {
        // MakeQuad's tiles are at most 10 m a side.
        CheckTriangleBudget(CountTriangles(w),
                            2.0 * std::ceil(size.x() / 10.0) * std::ceil(size.y() / 10.0), "quad",
                            TriangleLimit(options));
      } catch (const std::runtime_error& err) {
        ctx.Fail(q["size"], err.what());
      }
      CheckCornersInExtent(ctx, q["size"], "quad", Eigen::Vector3d(size.x(), size.y(), 0.0) / 2.0, X);
      const int mat = default_material();
      w.meshes.push_back(MakeQuad(name, size.x(), size.y(), Eigen::Isometry3d::Identity(), mat));
    } else if (const YAML::Node wl = e["wall"]) {
      ctx.CheckKeys(wl, "wall", {"from", "to", "height", "base", "textureless_sections"});
      if (!wl["from"] || !wl["to"]) ctx.Fail(wl, "wall needs 'from' and 'to'");
      const Eigen::Vector2d a = ctx.Vector<2>(wl["from"], "wall from");
      const Eigen::Vector2d bb = ctx.Vector<2>(wl["to"], "wall to");
      const double height = wl["height"] ? ctx.Positive(wl["height"], "wall height") : 3.0;
      const double base = wl["base"] ? ctx.Number(wl["base"], "wall base") : 0.0;
      std::vector<WallGap> gaps;
      if (const YAML::Node g = wl["textureless_sections"]) {
        if (!g.IsSequence()) ctx.Fail(g, "textureless_sections must be a list of [begin, end]");
        for (const auto& gi : g) {
          const Eigen::Vector2d be = ctx.Vector<2>(gi, "textureless section");
          gaps.push_back({be.x(), be.y()});
        }
      }
      const int mat = default_material();
      int gap_mat = -1;
      if (!gaps.empty()) {
        w.materials.push_back(TexturelessMaterial(name + "/textureless"));
        gap_mat = static_cast<int>(w.materials.size()) - 1;
      }
      try {
        AddWall(w.meshes, name, a, bb, base, height, mat, gaps, gap_mat);
      } catch (const std::invalid_argument& err) {
        ctx.Fail(wl, err.what());
      }
    } else if (const YAML::Node bi = e["builtin"]) {
      World inner;
      try {
        inner = MakeBuiltinWorld(ctx.String(bi, "builtin"));
      } catch (const std::invalid_argument& err) {
        ctx.Fail(bi, err.what());
      }
      const int base_mat = static_cast<int>(w.materials.size());
      for (auto& m : inner.meshes) {
        m.material += base_mat;
        w.meshes.push_back(std::move(m));
      }
      for (auto& m : inner.materials) w.materials.push_back(std::move(m));
      if (!start_from_builtin) {
        StartPose s = inner.start;
        s.p_WB = X * s.p_WB;
        const Eigen::Vector3d heading = X.linear() * Eigen::Vector3d(std::cos(s.yaw_rad),
                                                                     std::sin(s.yaw_rad), 0.0);
        s.yaw_rad = std::atan2(heading.y(), heading.x());
        start_from_builtin = s;
      }
      w.is_3d = w.is_3d || inner.is_3d;
    }
    TransformMeshes(w.meshes, first_mesh, X);
    if (!e["file"] && !e["builtin"]) OffsetUvs(w.meshes, first_mesh, i);
    if (const YAML::Node mo = e["material"]) {
      if (w.materials.size() == first_material) ctx.Fail(mo, "this entry has no material");
      for (std::size_t k = first_material; k < w.materials.size(); ++k) {
        // Textureless sections of a wall stay textureless.
        if (w.materials[k].textureless && e["wall"]) continue;
        ApplyMaterialOverrides(ctx, mo, dir, options, textures, w.materials[k]);
      }
    }
    for (std::size_t k = first_mesh; k < w.meshes.size(); ++k) {
      for (const auto& p : w.meshes[k].positions_W) {
        if (!p.allFinite()) ctx.Fail(e, "transform gives non-finite vertices");
      }
    }
    try {
      CheckTriangleBudget(0, static_cast<double>(CountTriangles(w)), what, TriangleLimit(options));
    } catch (const std::runtime_error& err) {
      ctx.Fail(e, err.what());
    }
  }

  if (const YAML::Node s = root["start"]) {
    ctx.CheckKeys(s, "start", {"position", "yaw_deg"});
    if (!s["position"]) ctx.Fail(s, "start needs a position [x, y, z]");
    w.start.p_WB = ctx.Vector<3>(s["position"], "start position");
    w.start.yaw_rad = s["yaw_deg"] ? ctx.Number(s["yaw_deg"], "yaw_deg") * kPi / 180.0 : 0.0;
  } else if (start_from_builtin) {
    w.start = *start_from_builtin;
  } else {
    w.start = DefaultStartPose(w.meshes);
  }
  return w;
}

}  // namespace

namespace {

World LoadUnchecked(const std::string& name_or_path, const LoadOptions& options) {
  if (IsGeneratedWorldName(name_or_path)) {
    try {
      return MakeGeneratedWorld(name_or_path);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(e.what());
    }
  }
  const auto names = BuiltinWorldNames();
  if (std::find(names.begin(), names.end(), name_or_path) != names.end()) {
    return MakeBuiltinWorld(name_or_path);
  }
  const std::string ext = Lower(fs::path(name_or_path).extension().string());
  std::error_code ec;
  if (!fs::exists(name_or_path, ec)) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    if (ext.empty()) {
      throw std::runtime_error("'" + name_or_path + "' is neither a built-in world (known: " +
                               list + ") nor an existing file");
    }
    throw std::runtime_error(name_or_path + ": world file not found");
  }
  World w;
  if (ext == ".yaml" || ext == ".yml") {
    w = LoadYamlScene(name_or_path, options);
  } else {
    w.name = name_or_path;
    AppendMeshFile(name_or_path, Eigen::Affine3d::Identity(), UpAxis::kAuto, options, w.meshes,
                   w.materials);
    w.start = DefaultStartPose(w.meshes);
  }
  return w;
}

}  // namespace

World LoadWorld(const std::string& name_or_path, const LoadOptions& options) {
  // Generated and built-in worlds too: a generator's parameters are bounded by
  // design, and this says so if a change breaks that.
  const std::size_t max_triangles = TriangleLimit(options);
  World w = LoadUnchecked(name_or_path, options);
  CheckWorldLimits(w, name_or_path, max_triangles);
  return w;
}

}  // namespace wallflow::worlds
