#include "worlds/mesh_file.h"

#include "render/image_io.h"
#include "worlds/child_process.h"
#include "worlds/limits.h"
#include "worlds/whole_file_io.h"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/BaseImporter.h>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// One line: assimp's messages sometimes carry newlines.
std::string OneLine(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

/// glTF URIs may be percent-encoded ("my%20texture.png").
std::string PercentDecode(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

/// A texture path as written in a material file, resolved against the mesh
/// file's folder. Windows separators ("map_Kd .\tex.jpg", as in assimp's spider
/// OBJ) become '/'; a "file://" prefix is dropped.
fs::path ResolveTexturePath(const fs::path& mesh_dir, std::string written) {
  std::replace(written.begin(), written.end(), '\\', '/');
  if (written.rfind("file://", 0) == 0) written = written.substr(7);
  fs::path p(written);
  if (p.is_relative()) p = mesh_dir / p;
  p = p.lexically_normal();
  if (!fs::exists(p) && written.find('%') != std::string::npos) {
    fs::path decoded(PercentDecode(written));
    if (decoded.is_relative()) decoded = mesh_dir / decoded;
    if (fs::exists(decoded)) return decoded.lexically_normal();
  }
  return p;
}

std::shared_ptr<const cv::Mat> ReadTextureImage(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw std::runtime_error(path + ": texture file not found");
  }
  cv::Mat img = render::ReadImageQuiet(path, cv::IMREAD_COLOR);
  if (img.empty()) throw std::runtime_error(path + ": texture image cannot be decoded");
  return std::make_shared<const cv::Mat>(std::move(img));
}

std::shared_ptr<const cv::Mat> DecodeEmbedded(const aiTexture& tex, const std::string& who) {
  cv::Mat img;
  if (tex.mHeight == 0) {
    // Compressed (PNG/JPEG bytes): mWidth is the byte count.
    const cv::Mat bytes(1, static_cast<int>(tex.mWidth), CV_8UC1,
                        const_cast<aiTexel*>(tex.pcData));
    img = render::DecodeImageQuiet(bytes, cv::IMREAD_COLOR);
  } else {
    // Raw aiTexel rows are b, g, r, a.
    const cv::Mat bgra(static_cast<int>(tex.mHeight), static_cast<int>(tex.mWidth), CV_8UC4,
                       const_cast<aiTexel*>(tex.pcData));
    cv::cvtColor(bgra, img, cv::COLOR_BGRA2BGR);
  }
  if (img.empty()) throw std::runtime_error(who + ": embedded texture cannot be decoded");
  return std::make_shared<const cv::Mat>(std::move(img));
}

Eigen::Matrix4d ToEigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d e;
  e << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3,
      m.d4;
  return e;
}

UpAxis ResolveUpAxis(UpAxis up, const std::string& ext, const aiScene& scene) {
  if (up != UpAxis::kAuto) return up;
  if (ext == ".gltf" || ext == ".glb") return UpAxis::kY;
  if (ext == ".fbx" && scene.mMetaData) {
    int axis = 2;
    if (scene.mMetaData->Get("UpAxis", axis) && axis == 1) return UpAxis::kY;
  }
  return UpAxis::kZ;
}

struct Loader {
  const aiScene& scene;
  std::string path;
  fs::path dir;
  const LoadOptions& options;
  std::vector<render::Mesh>& meshes;
  int material_base;
  std::size_t depth_limit = 256;  // Guards against node cycles.
  std::size_t triangles = 0;      // In `meshes` so far: instancing is bounded too.

  void Visit(const aiNode& node, const Eigen::Matrix4d& X_WN, std::size_t depth) {
    ThrowIfInterrupted(options, path);
    if (depth > depth_limit) {
      throw std::runtime_error(path + ": node hierarchy deeper than " +
                               std::to_string(depth_limit) + " (a cycle?)");
    }
    const Eigen::Matrix4d X = X_WN * ToEigen(node.mTransformation);
    for (unsigned k = 0; k < node.mNumMeshes; ++k) {
      const unsigned mi = node.mMeshes[k];
      if (mi >= scene.mNumMeshes) {
        throw std::runtime_error(path + ": node '" + node.mName.C_Str() + "' references mesh " +
                                 std::to_string(mi) + " of " + std::to_string(scene.mNumMeshes));
      }
      AddMesh(*scene.mMeshes[mi], X, mi);
    }
    for (unsigned c = 0; c < node.mNumChildren; ++c) {
      if (node.mChildren[c]) Visit(*node.mChildren[c], X, depth + 1);
    }
  }

  void AddMesh(const aiMesh& am, const Eigen::Matrix4d& X, unsigned index) {
    CheckTriangleBudget(triangles, am.mNumFaces, path, TriangleLimit(options));
    render::Mesh m;
    const std::string mesh_name = am.mName.length > 0 ? am.mName.C_Str() : "";
    m.name = path + ":" + (mesh_name.empty() ? "mesh" + std::to_string(index) : mesh_name);
    const Eigen::Matrix3d A = X.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = X.topRightCorner<3, 1>();
    m.positions_W.reserve(am.mNumVertices);
    for (unsigned v = 0; v < am.mNumVertices; ++v) {
      const aiVector3D& p = am.mVertices[v];
      const Eigen::Vector3d q = A * Eigen::Vector3d(p.x, p.y, p.z) + t;
      if (!q.allFinite()) {
        throw std::runtime_error(path + ": mesh '" + mesh_name + "' vertex " + std::to_string(v) +
                                 " is not finite");
      }
      if (!(q.cwiseAbs().maxCoeff() <= kMaxWorldCoordinate_m)) {
        std::ostringstream where;
        where << q.x() << ", " << q.y() << ", " << q.z();
        throw std::runtime_error(path + ": mesh '" + mesh_name + "' vertex " + std::to_string(v) +
                                 " at (" + where.str() + ") m is beyond " +
                                 std::to_string(static_cast<long>(kMaxWorldCoordinate_m)) +
                                 " m from the origin (kMaxWorldCoordinate_m)");
      }
      m.positions_W.push_back(q.cast<float>());
    }
    if (am.HasTextureCoords(0)) {
      m.uvs.reserve(am.mNumVertices);
      for (unsigned v = 0; v < am.mNumVertices; ++v) {
        m.uvs.emplace_back(am.mTextureCoords[0][v].x, am.mTextureCoords[0][v].y);
      }
    }
    for (unsigned f = 0; f < am.mNumFaces; ++f) {
      const aiFace& face = am.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines: nothing to hit
      Eigen::Vector3i tri;
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= am.mNumVertices) {
          throw std::runtime_error(path + ": mesh '" + mesh_name + "' face " + std::to_string(f) +
                                   " index " + std::to_string(face.mIndices[k]) +
                                   " out of range (" + std::to_string(am.mNumVertices) +
                                   " vertices)");
        }
        tri[k] = static_cast<int>(face.mIndices[k]);
      }
      m.triangles.push_back(tri);
    }
    if (m.triangles.empty()) return;
    triangles += m.triangles.size();
    m.material = material_base + static_cast<int>(std::min(am.mMaterialIndex,
                                                           scene.mNumMaterials - 1));
    meshes.push_back(std::move(m));
  }
};

/// Formats whose files must begin with a magic word, checked before assimp
/// parses them: assimp 5.2's PLY reader crashes (SIGSEGV) on a file of zero
/// bytes instead of rejecting it. PLY files begin with "ply" and a line end.
void CheckMagic(const std::string& path, const std::string& ext) {
  if (ext != ".ply") return;
  std::ifstream in(path, std::ios::binary);
  char head[4] = {};
  in.read(head, 4);
  const bool ok = in.gcount() == 4 && head[0] == 'p' && head[1] == 'l' && head[2] == 'y' &&
                  (head[3] == '\n' || head[3] == '\r');
  if (!ok) throw std::runtime_error(path + ": not a PLY file (it must begin with the line 'ply')");
}

/// Headers that declare element counts (OFF, PLY) are checked against the file
/// size before assimp reserves memory for them: assimp 5.2 would try to reserve
/// hundreds of gigabytes for assimp's own OutOfMemory.off and, with Linux
/// overcommit, grind instead of failing. Every element takes at least one byte.
void CheckDeclaredCounts(const std::string& path, const std::string& ext) {
  if (ext != ".off" && ext != ".ply") return;
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) return;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  double declared = 0.0;
  if (ext == ".off") {
    std::getline(in, line);  // "OFF" (counts may follow on the same line)
    std::string rest = line.size() > 3 ? line.substr(3) : "";
    while (rest.find_first_not_of(" \t\r") == std::string::npos && std::getline(in, line)) {
      if (!line.empty() && line[0] == '#') continue;
      rest = line;
    }
    std::istringstream counts(rest);
    double nv = 0, nf = 0;
    counts >> nv >> nf;
    declared = nv + nf;
  } else {
    // assimp 5.2 spins without end of file on a header that never ends, and on
    // an "end_header" glued to other bytes, which it does not take for the end
    // (both found by tests/fuzz/fuzz_mesh.cpp): the header must end with a line
    // that is "end_header" alone, give or take blanks.
    bool end_header = false;
    for (int i = 0; i < 1000 && std::getline(in, line); ++i) {
      std::istringstream words(line);
      std::string kw, name;
      words >> kw;
      if (kw.rfind("end_header", 0) == 0) {
        std::string extra;
        if (kw != "end_header" || (words >> extra)) {
          throw std::runtime_error(path + ": PLY header line " + std::to_string(i + 1) +
                                   ": 'end_header' must stand alone on its line");
        }
        end_header = true;
        break;
      }
      std::string count;
      if (kw == "element") {
        // An element without a name and a count ("element 500370136", fuzz_mesh) made
        // assimp 5.2 grow past 5 GB on a 2 KB file until the deadline stopped it.
        if (!(words >> name >> count)) {
          throw std::runtime_error(path + ": PLY header line " + std::to_string(i + 1) +
                                   ": an element needs a name and a count ('element NAME "
                                   "COUNT')");
        }
        // A count that is not a whole number ("element 770136 2.802455", fuzz_mesh)
        // kept assimp 5.2 busy for 12 s on a 3 KB file before it refused it.
        if (count.find_first_not_of("0123456789") != std::string::npos) {
          throw std::runtime_error(path + ": PLY header line " + std::to_string(i + 1) +
                                   ": element '" + name + "' count '" + count +
                                   "' is not a whole number");
        }
        declared += std::stod(count);
      }
    }
    if (!end_header) {
      throw std::runtime_error(path + ": PLY header has no end_header line in its first 1000 lines");
    }
  }
  if (declared > static_cast<double>(size)) {
    // Declared counts are text of any size ("8e36"): printed as a double, never cast.
    std::ostringstream count;
    count << std::setprecision(declared < 1e15 ? 15 : 3) << declared;
    throw std::runtime_error(path + ": header declares " + count.str() +
                             " elements but the file has only " + std::to_string(size) + " bytes");
  }
}

/// A binary glTF's header declares the file's length and its first chunk's
/// (offsets 8 and 12, little-endian, in both versions 1 and 2); assimp 5.2
/// allocates and fills the chunk before it compares either with the file, so
/// 100 bytes declaring a 1.7 GB chunk took 8 s and 1.7 GB to refuse (found by
/// tests/fuzz/fuzz_mesh.cpp). Files without the magic are left to assimp.
void CheckGlbLengths(const std::string& path, const std::string& ext) {
  if (ext != ".glb") return;
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) return;
  std::ifstream in(path, std::ios::binary);
  unsigned char head[16] = {};
  in.read(reinterpret_cast<char*>(head), sizeof head);
  if (in.gcount() < static_cast<std::streamsize>(sizeof head) ||
      std::memcmp(head, "glTF", 4) != 0) {
    return;
  }
  const auto u32 = [&](int at) {
    return static_cast<std::uint32_t>(head[at]) | static_cast<std::uint32_t>(head[at + 1]) << 8 |
           static_cast<std::uint32_t>(head[at + 2]) << 16 |
           static_cast<std::uint32_t>(head[at + 3]) << 24;
  };
  for (const auto& [at, what] : {std::pair{8, "a length of"}, std::pair{12, "a first chunk of"}}) {
    if (u32(at) > size) {
      throw std::runtime_error(path + ": binary glTF header declares " + what + " " +
                               std::to_string(u32(at)) + " bytes but the file has only " +
                               std::to_string(size));
    }
  }
}

}  // namespace

render::Material WithTextureFile(render::Material material, const std::string& path) {
  material.texture = ReadTextureImage(path);
  material.texture_source = path;
  material.textureless = false;
  material.procedural.enabled = false;
  return material;
}

namespace {

/// Leaves `importer` only the readers that claim the extension `ext` (".glb").
/// When those refuse the bytes, assimp 5.2 goes on to guess the format from
/// the content with every other reader, and the guesses are where malformed
/// files hurt (found by tests/fuzz/fuzz_mesh.cpp): a 53-byte PLY header named
/// .glb hung the PLY reader, and 5 KB of broken .glb kept the other readers busy
/// 8 s in 1.7 GB. A file is read as what its name says or not at all.
void KeepOnlyReadersOf(Assimp::Importer& importer, const std::string& path,
                       const std::string& ext) {
  const std::string bare = ext.empty() ? ext : ext.substr(1);
  std::vector<Assimp::BaseImporter*> others;
  for (std::size_t i = 0; i < importer.GetImporterCount(); ++i) {
    Assimp::BaseImporter* reader = importer.GetImporter(i);
    std::set<std::string> extensions;
    reader->GetExtensionList(extensions);
    if (extensions.count(bare) == 0) others.push_back(reader);
  }
  if (others.size() == importer.GetImporterCount()) {
    std::string known;
    importer.GetExtensionList(known);  // "*.3d;*.3ds;..." -> ".3d .3ds ..."
    std::replace(known.begin(), known.end(), ';', ' ');
    for (auto at = known.find('*'); at != std::string::npos; at = known.find('*')) known.erase(at, 1);
    throw std::runtime_error(path + ": no mesh reader for the extension '" + ext +
                             "' (a YAML scene ends in .yaml; assimp reads " + known + ")");
  }
  for (Assimp::BaseImporter* reader : others) {
    importer.UnregisterLoader(reader);  // the importer no longer owns it
    delete reader;
  }
}

/// Reads the file with assimp in this process, appending to meshes and
/// materials (and a missing texture's warning to `warnings`, unprinted);
/// `triangles_before` counts the world's triangles so far, for the budget.
/// Path and format checks are the caller's.
void ImportInProcess(const std::string& path, const std::string& ext, const Eigen::Affine3d& X_WF,
                     UpAxis up, const LoadOptions& options, std::size_t triangles_before,
                     std::vector<render::Mesh>& meshes, std::vector<render::Material>& materials,
                     std::vector<std::string>& warnings) {
  Assimp::Importer importer;
  importer.SetIOHandler(new WholeFileIOSystem());  // the importer owns and deletes it
  KeepOnlyReadersOf(importer, path, ext);
  // Keep points and lines out of the output; they have nothing to hit.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_GenUVCoords | aiProcess_TransformUVCoords |
                         aiProcess_SortByPType | aiProcess_FindInvalidData |
                         aiProcess_ValidateDataStructure;
  const aiScene* scene = importer.ReadFile(path, flags);
  if (!scene) {
    throw std::runtime_error(path + ": cannot read mesh: " + OneLine(importer.GetErrorString()));
  }
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || !scene->mRootNode) {
    throw std::runtime_error(path + ": mesh file is incomplete (no scene graph)");
  }
  if (scene->mNumMeshes == 0 || scene->mNumMaterials == 0) {
    throw std::runtime_error(path + ": no meshes in file");
  }
  const fs::path dir = fs::path(path).parent_path();

  // Materials: diffuse colour, diffuse/base-colour texture (file or embedded).
  const int material_base = static_cast<int>(materials.size());
  std::map<std::string, std::shared_ptr<const cv::Mat>> cache;
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) {
    const aiMaterial& am = *scene->mMaterials[i];
    render::Material mat;
    aiString name;
    mat.name = am.Get(AI_MATKEY_NAME, name) == AI_SUCCESS ? name.C_Str() : "";
    if (mat.name.empty()) mat.name = "material" + std::to_string(i);
    aiColor4D colour;
    if (am.Get(AI_MATKEY_BASE_COLOR, colour) == AI_SUCCESS ||
        am.Get(AI_MATKEY_COLOR_DIFFUSE, colour) == AI_SUCCESS) {
      mat.albedo_rgb = Eigen::Vector3f(colour.r, colour.g, colour.b).cwiseMax(0.0f).cwiseMin(1.0f);
    }
    aiString tex_path;
    bool has_tex = false;
    for (aiTextureType type : {aiTextureType_DIFFUSE, aiTextureType_BASE_COLOR}) {
      if (am.GetTextureCount(type) > 0 && am.GetTexture(type, 0, &tex_path) == AI_SUCCESS &&
          tex_path.length > 0) {
        has_tex = true;
        break;
      }
    }
    if (has_tex) {
      const std::string written = tex_path.C_Str();
      if (const aiTexture* embedded = scene->GetEmbeddedTexture(written.c_str())) {
        // "*N" indexes aiScene::mTextures; GLB may also name them.
        long idx = -1;
        for (unsigned t = 0; t < scene->mNumTextures; ++t) {
          if (scene->mTextures[t] == embedded) idx = t;
        }
        const std::string key = "embedded:" + std::to_string(idx);
        auto& img = cache[key];
        if (!img) img = DecodeEmbedded(*embedded, path + " (" + key + ")");
        mat.texture = img;
        mat.texture_source = path + " " + key;
      } else if (!written.empty() && written[0] == '*') {
        throw std::runtime_error(path + ": material '" + mat.name +
                                 "' references missing embedded texture " + written);
      } else {
        const std::string file = ResolveTexturePath(dir, written).string();
        auto& img = cache[file];
        if (!img) {
          try {
            img = ReadTextureImage(file);
          } catch (const std::runtime_error& e) {
            if (!options.allow_missing_textures) {
              throw std::runtime_error(std::string(e.what()) + " (material '" + mat.name +
                                       "' of " + path + ")");
            }
            warnings.push_back(std::string(e.what()) + " (material '" + mat.name + "' of " +
                               path + "): rendered flat");
          }
        }
        if (img) {
          mat.texture = img;
          mat.texture_source = file;
        }
      }
    }
    materials.push_back(std::move(mat));
  }

  const UpAxis axis = ResolveUpAxis(up, ext, *scene);
  Eigen::Matrix4d X_up = Eigen::Matrix4d::Identity();
  if (axis == UpAxis::kY) {
    // Rx(+90 deg): y_F (up) -> z_W, z_F -> -y_W.
    X_up.topLeftCorner<3, 3>() << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  }
  const std::size_t first_mesh = meshes.size();
  Loader loader{*scene, path, dir, options, meshes, material_base};
  loader.triangles = triangles_before;
  loader.Visit(*scene->mRootNode, X_WF.matrix() * X_up, 0);
  if (meshes.size() == first_mesh) throw std::runtime_error(path + ": no triangles in file");
}

/// The child's answer to its parent: meshes and materials as bytes, each
/// texture image once (materials that share one keep sharing it).
class Packer {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void Put(const std::string& s) {
    Put<std::uint64_t>(s.size());
    bytes_ += s;
  }
  /// Eigen's fixed-size vectors are not trivially copyable by the standard's
  /// definition but are their scalars in a row: sent as those.
  template <typename T>
  void PutArray(const std::vector<T>& v) {
    static_assert(sizeof(T) == T::SizeAtCompileTime * sizeof(typename T::Scalar));
    Put<std::uint64_t>(v.size());
    if (!v.empty()) bytes_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  std::string Take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

class Unpacker {
 public:
  Unpacker(const std::string& bytes, const std::string& who) : bytes_(bytes), who_(who) {}
  template <typename T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    std::memcpy(&v, Take(sizeof v), sizeof v);
    return v;
  }
  std::string GetString() {
    const auto n = Get<std::uint64_t>();
    return std::string(Take(n), n);
  }
  template <typename T>
  std::vector<T> GetArray() {
    static_assert(sizeof(T) == T::SizeAtCompileTime * sizeof(typename T::Scalar));
    const auto n = Get<std::uint64_t>();
    if (n > bytes_.size() / sizeof(T)) Corrupt();
    std::vector<T> v(n);
    const char* bytes = Take(n * sizeof(T));
    if (n > 0) std::memcpy(static_cast<void*>(v.data()), bytes, n * sizeof(T));
    return v;
  }
  bool Done() const { return pos_ == bytes_.size(); }

 private:
  const char* Take(std::size_t n) {
    if (n > bytes_.size() - pos_) Corrupt();
    const char* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }
  [[noreturn]] void Corrupt() const {
    throw std::runtime_error(who_ + ": the importer's answer is truncated");
  }
  const std::string& bytes_;
  const std::string& who_;
  std::size_t pos_ = 0;
};

std::string Pack(const std::vector<render::Mesh>& meshes,
                 const std::vector<render::Material>& materials,
                 const std::vector<std::string>& warnings) {
  Packer out;
  out.Put<std::uint64_t>(warnings.size());
  for (const auto& w : warnings) out.Put(w);
  std::map<const cv::Mat*, std::int32_t> texture_index;
  std::vector<const cv::Mat*> textures;
  for (const auto& m : materials) {
    if (m.texture && texture_index.emplace(m.texture.get(), textures.size()).second) {
      textures.push_back(m.texture.get());
    }
  }
  out.Put<std::uint64_t>(textures.size());
  for (const cv::Mat* t : textures) {
    const cv::Mat img = t->isContinuous() ? *t : t->clone();
    out.Put<std::int32_t>(img.rows);
    out.Put<std::int32_t>(img.cols);
    out.Put<std::int32_t>(img.type());
    out.Put(std::string(reinterpret_cast<const char*>(img.data), img.total() * img.elemSize()));
  }
  out.Put<std::uint64_t>(materials.size());
  for (const auto& m : materials) {
    out.Put(m.name);
    for (int c = 0; c < 3; ++c) out.Put(m.albedo_rgb[c]);
    out.Put<std::uint8_t>(m.textureless);
    out.Put<std::int32_t>(m.texture ? texture_index.at(m.texture.get()) : -1);
    out.Put(m.texture_source);
    out.Put(m.procedural);
  }
  out.Put<std::uint64_t>(meshes.size());
  for (const auto& m : meshes) {
    out.Put(m.name);
    out.PutArray(m.positions_W);
    out.PutArray(m.triangles);
    out.PutArray(m.uvs);
    out.Put<std::int32_t>(m.material);
  }
  return out.Take();
}

/// Appends what Pack wrote, material indices shifted past `materials`.
void Unpack(const std::string& bytes, const std::string& who, std::vector<render::Mesh>& meshes,
            std::vector<render::Material>& materials, std::vector<std::string>& warnings) {
  Unpacker in(bytes, who);
  const auto n_warnings = in.Get<std::uint64_t>();
  for (std::uint64_t i = 0; i < n_warnings; ++i) warnings.push_back(in.GetString());
  const auto n_textures = in.Get<std::uint64_t>();
  std::vector<std::shared_ptr<const cv::Mat>> images;
  for (std::uint64_t i = 0; i < n_textures; ++i) {
    const auto rows = in.Get<std::int32_t>();
    const auto cols = in.Get<std::int32_t>();
    const auto type = in.Get<std::int32_t>();
    const std::string pixels = in.GetString();
    cv::Mat img(rows, cols, type);
    if (pixels.size() != img.total() * img.elemSize()) {
      throw std::runtime_error(who + ": the importer's answer is truncated");
    }
    if (!pixels.empty()) std::memcpy(img.data, pixels.data(), pixels.size());
    images.push_back(std::make_shared<const cv::Mat>(std::move(img)));
  }
  const int material_base = static_cast<int>(materials.size());
  const auto n_materials = in.Get<std::uint64_t>();
  for (std::uint64_t i = 0; i < n_materials; ++i) {
    render::Material m;
    m.name = in.GetString();
    for (int c = 0; c < 3; ++c) m.albedo_rgb[c] = in.Get<float>();
    m.textureless = in.Get<std::uint8_t>() != 0;
    const auto t = in.Get<std::int32_t>();
    if (t >= 0) m.texture = images.at(static_cast<std::size_t>(t));
    m.texture_source = in.GetString();
    m.procedural = in.Get<render::ProceduralTexture>();
    materials.push_back(std::move(m));
  }
  const auto n_meshes = in.Get<std::uint64_t>();
  for (std::uint64_t i = 0; i < n_meshes; ++i) {
    render::Mesh m;
    m.name = in.GetString();
    m.positions_W = in.GetArray<Eigen::Vector3f>();
    m.triangles = in.GetArray<Eigen::Vector3i>();
    m.uvs = in.GetArray<Eigen::Vector2f>();
    m.material = material_base + in.Get<std::int32_t>();
    meshes.push_back(std::move(m));
  }
  if (!in.Done()) throw std::runtime_error(who + ": the importer's answer has trailing bytes");
}

}  // namespace

double ImporterDeadline_s(std::uintmax_t bytes) {
  return 20.0 + std::ceil(static_cast<double>(bytes) / double(1 << 20));
}

void AppendMeshFile(const std::string& path, const Eigen::Affine3d& X_WF, UpAxis up,
                    const LoadOptions& options, std::vector<render::Mesh>& meshes,
                    std::vector<render::Material>& materials) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw std::runtime_error(path + ": mesh file not found");
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": not a regular file");

  const std::string ext = Lower(fs::path(path).extension().string());
  CheckMagic(path, ext);
  CheckDeclaredCounts(path, ext);
  CheckGlbLengths(path, ext);
  std::size_t triangles = 0;
  for (const auto& m : meshes) triangles += m.triangles.size();
  // Warnings come back with the world (the child's stderr is discarded, for
  // assimp's own lines) and are printed once it has loaded.
  std::vector<std::string> warnings;
  if (!options.isolate_importer) {
    ImportInProcess(path, ext, X_WF, up, options, triangles, meshes, materials, warnings);
  } else {
    LoadOptions child_options = options;
    child_options.interrupted = nullptr;  // the parent watches for Ctrl-C
    const auto bytes = fs::file_size(path, ec);
    const double deadline_s = options.importer_timeout_s > 0.0 ? options.importer_timeout_s
                              : ImporterDeadline_s(ec ? 0 : bytes);
    const std::string answer = RunInChild(
        [&] {
          std::vector<render::Mesh> child_meshes;
          std::vector<render::Material> child_materials;
          std::vector<std::string> child_warnings;
          ImportInProcess(path, ext, X_WF, up, child_options, triangles, child_meshes,
                          child_materials, child_warnings);
          return Pack(child_meshes, child_materials, child_warnings);
        },
        ChildLimits{.timeout_s = deadline_s, .memory_bytes = HalfPhysicalMemory()},
        options.interrupted, path);
    Unpack(answer, path, meshes, materials, warnings);
  }
  for (const auto& w : warnings) std::cerr << "warning: " << w << "\n";
}

}  // namespace wallflow::worlds
