// Mesh files through assimp: files written by the test (independent of the
// loader), the textured samples copied from assimp's corpus, and its malformed
// inputs.

#include "worlds/limits.h"
#include "worlds/mesh_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <map>
#include <set>
#include <random>

#include "render/scene.h"
#include "worlds/world.h"

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Positions go through float (assimp) and one 4x4 double transform.
constexpr double kPosTol_m = 1e-6;

const std::string kData = std::string(WALLFLOW_SOURCE_DIR) + "/data/meshes/";

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("wallflow_mesh_file_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void Write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

/// A small BGR image with a distinct value in every pixel, so any flip, swap or
/// resampling shows.
cv::Mat Pattern(int w, int h) {
  cv::Mat img(h, w, CV_8UC3);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      img.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uchar>(10 + 20 * c),
                                          static_cast<uchar>(15 + 30 * r), static_cast<uchar>(200));
    }
  }
  return img;
}

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

World LoadFile(const std::string& path, const LoadOptions& options = {}) {
  World w;
  AppendMeshFile(path, Eigen::Affine3d::Identity(), UpAxis::kAuto, options, w.meshes, w.materials);
  return w;
}

std::size_t VertexCount(const World& w) {
  std::size_t n = 0;
  for (const auto& m : w.meshes) n += m.positions_W.size();
  return n;
}

TEST(MeshFile, ObjWithMtlAndPngLoadsItsTexture) {
  const fs::path dir = TempDir("obj");
  const cv::Mat pattern = Pattern(4, 2);
  ASSERT_TRUE(cv::imwrite((dir / "checker.png").string(), pattern));
  Write(dir / "quad.mtl", "newmtl painted\nKd 0.2 0.4 0.6\nmap_Kd checker.png\n");
  Write(dir / "quad.obj",
        "mtllib quad.mtl\n"
        "v 0 0 0\nv 2 0 0\nv 2 0 3\nv 0 0 3\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "usemtl painted\nf 1/1 2/2 3/3 4/4\n");
  const World w = LoadFile((dir / "quad.obj").string());
  ASSERT_EQ(w.meshes.size(), 1u);
  const auto& m = w.meshes[0];
  ASSERT_EQ(m.positions_W.size(), 4u);
  EXPECT_EQ(m.triangles.size(), 2u);  // the quad, triangulated
  // OBJ has no up convention: taken as Z-up, unchanged.
  const std::vector<Eigen::Vector3f> expected = {{0, 0, 0}, {2, 0, 0}, {2, 0, 3}, {0, 0, 3}};
  for (const auto& e : expected) {
    double best = 1e9;
    for (const auto& p : m.positions_W) best = std::min(best, double((p - e).norm()));
    EXPECT_LT(best, kPosTol_m) << e.transpose();
  }
  // UVs in the OpenGL convention the renderer samples (v = 0 the bottom row):
  // OBJ's vt pass through unchanged.
  ASSERT_EQ(m.uvs.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    if ((m.positions_W[i] - Eigen::Vector3f(0, 0, 0)).norm() < 1e-6) {
      EXPECT_FLOAT_EQ(m.uvs[i].x(), 0.0f);
      EXPECT_FLOAT_EQ(m.uvs[i].y(), 0.0f);
    }
    if ((m.positions_W[i] - Eigen::Vector3f(2, 0, 3)).norm() < 1e-6) {
      EXPECT_FLOAT_EQ(m.uvs[i].x(), 1.0f);
      EXPECT_FLOAT_EQ(m.uvs[i].y(), 1.0f);
    }
  }
  const auto& mat = w.materials.at(m.material);
  EXPECT_EQ(mat.name, "painted");
  EXPECT_NEAR(mat.albedo_rgb.y(), 0.4f, 1e-6);
  ASSERT_TRUE(mat.texture);
  EXPECT_TRUE(SameImage(*mat.texture, pattern));
  EXPECT_THAT(mat.texture_source, HasSubstr("checker.png"));
  fs::remove_all(dir);
}

TEST(MeshFile, MissingTextureNamesTheFileUnlessAllowed) {
  const fs::path dir = TempDir("missing");
  Write(dir / "m.mtl", "newmtl lost\nKd 1 0 0\nmap_Kd not_there.png\n");
  Write(dir / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                       "usemtl lost\nf 1/1 2/2 3/3\n");
  const std::string path = (dir / "m.obj").string();
  EXPECT_THAT([&] { LoadFile(path); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("not_there.png")));
  // One warning line, whether assimp ran in a child process (the warning comes
  // back with the world) or in this one.
  for (const bool isolate : {false, true}) {
    testing::internal::CaptureStderr();
    LoadFile(path, LoadOptions{.allow_missing_textures = true, .isolate_importer = isolate});
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_THAT(err, ::testing::MatchesRegex("warning: [^\n]*not_there.png[^\n]*: rendered flat\n"))
        << "isolate " << isolate;
  }
  const World w = LoadFile(path, LoadOptions{.allow_missing_textures = true});
  ASSERT_EQ(w.meshes.size(), 1u);
  EXPECT_FALSE(w.materials.at(w.meshes[0].material).texture);
  EXPECT_NEAR(w.materials.at(w.meshes[0].material).albedo_rgb.x(), 1.0f, 1e-6);
  fs::remove_all(dir);
}

TEST(MeshFile, BackslashTexturePathsResolve) {
  const fs::path dir = TempDir("backslash");
  fs::create_directories(dir / "tex");
  const cv::Mat pattern = Pattern(3, 5);
  ASSERT_TRUE(cv::imwrite((dir / "tex" / "p.png").string(), pattern));
  Write(dir / "b.mtl", "newmtl win\nKd 1 1 1\nmap_Kd .\\tex\\p.png\n");
  Write(dir / "b.obj", "mtllib b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                       "usemtl win\nf 1/1 2/2 3/3\n");
  const World w = LoadFile((dir / "b.obj").string());
  ASSERT_TRUE(w.materials.at(w.meshes[0].material).texture);
  EXPECT_TRUE(SameImage(*w.materials.at(w.meshes[0].material).texture, pattern));
  fs::remove_all(dir);
}

TEST(MeshFile, AsciiPlyLoadsPositions) {
  const fs::path dir = TempDir("ply");
  Write(dir / "tet.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1.5 0 0\n0 2.5 0\n0 0 3.5\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  const World w = LoadFile((dir / "tet.ply").string());
  ASSERT_EQ(VertexCount(w), 4u);
  Eigen::AlignedBox3f box;
  for (const auto& p : w.meshes[0].positions_W) box.extend(p);
  EXPECT_NEAR(box.max().x(), 1.5, kPosTol_m);
  EXPECT_NEAR(box.max().y(), 2.5, kPosTol_m);
  EXPECT_NEAR(box.max().z(), 3.5, kPosTol_m);
  EXPECT_NEAR(box.min().norm(), 0.0, kPosTol_m);
  EXPECT_EQ(w.meshes[0].triangles.size(), 4u);
  fs::remove_all(dir);
}

/// Base64 of raw bytes (for a glTF data URI), written here independently of
/// the loader.
std::string Base64(const std::string& bytes) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 |
                       (unsigned char)bytes[i + 2];
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = (unsigned char)bytes[i] << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8;
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

TEST(MeshFile, GltfNodeTransformAndYUpConversion) {
  const fs::path dir = TempDir("gltf");
  // One triangle, positions (1,2,3), (4,2,3), (1,5,3) in the glTF frame (Y up),
  // under a node translated by (10, 0, 0); indices 0,1,2 as uint16 (+2 pad).
  const float pos[9] = {1, 2, 3, 4, 2, 3, 1, 5, 3};
  const std::uint16_t idx[4] = {0, 1, 2, 0};
  std::string bin(reinterpret_cast<const char*>(pos), sizeof(pos));
  bin.append(reinterpret_cast<const char*>(idx), sizeof(idx));
  const std::string gltf = R"({
 "asset": {"version": "2.0"},
 "scene": 0, "scenes": [{"nodes": [0]}],
 "nodes": [{"mesh": 0, "translation": [10, 0, 0]}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
 "buffers": [{"byteLength": 44, "uri": "data:application/octet-stream;base64,)" +
                           Base64(bin) + R"("}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                 {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
 "accessors": [
  {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
   "min": [1, 2, 3], "max": [4, 5, 3]},
  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]
})";
  Write(dir / "tri.gltf", gltf);
  const World w = LoadFile((dir / "tri.gltf").string());
  ASSERT_EQ(VertexCount(w), 3u);
  // glTF is Y-up; W is Z-up: (x, y, z)_F -> (x, -z, y)_W after the node's
  // translation (10, 0, 0).
  const std::vector<Eigen::Vector3f> expected = {{11, -3, 2}, {14, -3, 2}, {11, -3, 5}};
  for (const auto& e : expected) {
    double best = 1e9;
    for (const auto& p : w.meshes[0].positions_W) best = std::min(best, double((p - e).norm()));
    EXPECT_LT(best, kPosTol_m) << e.transpose();
  }
  // Explicit Z-up keeps the file's coordinates.
  World z;
  AppendMeshFile((dir / "tri.gltf").string(), Eigen::Affine3d::Identity(), UpAxis::kZ, {},
                 z.meshes, z.materials);
  double best = 1e9;
  for (const auto& p : z.meshes[0].positions_W) {
    best = std::min(best, double((p - Eigen::Vector3f(11, 2, 3)).norm()));
  }
  EXPECT_LT(best, kPosTol_m);
  fs::remove_all(dir);
}

TEST(MeshFile, GltfWithDataUriPngIsEmbeddedAndUvsFollowTheOpenGlConvention) {
  const fs::path dir = TempDir("gltf_tex");
  const cv::Mat pattern = Pattern(4, 3);
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", pattern, png));
  // One triangle; glTF texcoords have their origin at the image's TOP-left.
  const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const float uv[6] = {0, 0, 1, 0, 0, 1};
  std::string bin(reinterpret_cast<const char*>(pos), sizeof(pos));
  bin.append(reinterpret_cast<const char*>(uv), sizeof(uv));
  const std::string gltf = R"({
 "asset": {"version": "2.0"},
 "scene": 0, "scenes": [{"nodes": [0]}],
 "nodes": [{"mesh": 0}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
 "materials": [{"name": "logo", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
 "textures": [{"source": 0}],
 "images": [{"uri": "data:image/png;base64,)" +
                           Base64(std::string(png.begin(), png.end())) + R"("}],
 "buffers": [{"byteLength": 60, "uri": "data:application/octet-stream;base64,)" +
                           Base64(bin) + R"("}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                 {"buffer": 0, "byteOffset": 36, "byteLength": 24}],
 "accessors": [
  {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
   "min": [0, 0, 0], "max": [1, 1, 0]},
  {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}]
})";
  Write(dir / "tex.gltf", gltf);
  const World w = LoadFile((dir / "tex.gltf").string());
  ASSERT_EQ(w.meshes.size(), 1u);
  const auto& m = w.meshes[0];
  const auto& mat = w.materials.at(m.material);
  ASSERT_TRUE(mat.texture);
  EXPECT_TRUE(SameImage(*mat.texture, pattern));
  EXPECT_THAT(mat.texture_source, HasSubstr("embedded:0"));
  // The vertex with glTF texcoord (0, 0), the top-left texel, has OpenGL v = 1
  // (top row); the one with glTF (0, 1), bottom-left, has v = 0. Vertex 0 is
  // at the origin, vertex 2 at (0, 1, 0)_F = (0, 0, 1)_W.
  ASSERT_EQ(m.uvs.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    if (m.positions_W[i].norm() < 1e-6) {
      EXPECT_NEAR(m.uvs[i].x(), 0.0, 1e-6);
      EXPECT_NEAR(m.uvs[i].y(), 1.0, 1e-6);
    }
    if ((m.positions_W[i] - Eigen::Vector3f(0, 0, 1)).norm() < 1e-6) {
      EXPECT_NEAR(m.uvs[i].y(), 0.0, 1e-6);
    }
  }
  fs::remove_all(dir);
}

TEST(MeshFile, BoxTexturedGltfAndGlbCarryTheCesiumTexture) {
  const cv::Mat logo = cv::imread(kData + "BoxTextured-glTF/CesiumLogoFlat.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(logo.empty());
  for (const std::string file :
       {"BoxTextured-glTF/BoxTextured.gltf", "BoxTextured-glTF-Binary/BoxTextured.glb"}) {
    const World w = LoadFile(kData + file);
    // The Khronos sample: a unit cube, 24 vertices (4 per face), 12 triangles.
    ASSERT_EQ(VertexCount(w), 24u) << file;
    std::size_t tris = 0;
    Eigen::AlignedBox3f box;
    for (const auto& m : w.meshes) {
      tris += m.triangles.size();
      for (const auto& p : m.positions_W) box.extend(p);
      EXPECT_EQ(m.uvs.size(), m.positions_W.size());
    }
    EXPECT_EQ(tris, 12u);
    EXPECT_NEAR(box.min().x(), -0.5, kPosTol_m);
    EXPECT_NEAR(box.max().z(), 0.5, kPosTol_m);
    const auto& mat = w.materials.at(w.meshes[0].material);
    ASSERT_TRUE(mat.texture) << file;
    EXPECT_EQ(mat.texture->type(), CV_8UC3);
    EXPECT_TRUE(SameImage(*mat.texture, logo)) << file;
    if (file.ends_with(".glb")) {
      EXPECT_THAT(mat.texture_source, HasSubstr("embedded:0"));
    } else {
      EXPECT_THAT(mat.texture_source, HasSubstr("CesiumLogoFlat.png"));
    }
    EXPECT_NO_THROW(render::Scene(w.meshes, w.materials));
  }
}

TEST(MeshFile, SpiderObjWithWindowsPathsLoadsAllTextures) {
  const World w = LoadFile(kData + "spider_obj/spider.obj");
  int textured = 0;
  for (const auto& m : w.meshes) {
    if (w.materials.at(m.material).texture) ++textured;
  }
  EXPECT_GT(textured, 0);
  for (const std::string name : {"Skin", "Brusttex", "HLeibTex", "BeinTex", "Augentex"}) {
    bool found = false;
    for (const auto& mat : w.materials) {
      if (mat.name == name) {
        found = true;
        EXPECT_TRUE(mat.texture) << name;
      }
    }
    EXPECT_TRUE(found) << name;
  }
}

// Header counts beyond any integer (found by fuzz_mesh under UBSan: the error
// message cast 8.9e36 to long long) are refused with the count as written.
TEST(MeshFile, HeaderCountsBeyondAnyIntegerAreRefusedNamingThem) {
  const fs::path dir = TempDir("huge_counts");
  Write(dir / "huge.off", "OFF\n" + std::string(37, '8') + " 1 0\n");
  Write(dir / "huge.ply", "ply\nformat ascii 1.0\nelement vertex " + std::string(37, '8') +
                              "\nproperty float x\nend_header\n");
  const std::map<std::string, std::string> expected = {{"huge.off", "declares 8.89e+36 elements"},
                                                       {"huge.ply", "declares 8.89e+36 elements"}};
  for (const auto& [name, what] : expected) {
    const std::string path = (dir / name).string();
    EXPECT_THAT([&] { LoadFile(path); },
                ::testing::ThrowsMessage<std::runtime_error>(::testing::AllOf(HasSubstr(path), HasSubstr(what))));
  }
  fs::remove_all(dir);
}

/// assimp reads a file with the readers its extension names and no other: it
/// used to go on guessing the format from the bytes with every reader, and the
/// guesses were where malformed files hurt (fuzz_mesh findings).
TEST(MeshFile, ReadAsWhatTheNameSays) {
  const fs::path dir = TempDir("named");
  // A PLY header that never ends, named .glb: the glTF readers refuse it, and
  // the PLY reader the guess picked then spun until the importer's deadline.
  Write(dir / "ply_inside.glb", std::string("ply\nformat ascii 1.0.element vertex 3p\nce\nsply\n") +
                                    '\0' + "e1 2\n");
  const std::string glb = (dir / "ply_inside.glb").string();
  EXPECT_THAT([&] { LoadFile(glb, {.importer_timeout_s = 20.0}); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  ::testing::AllOf(HasSubstr(glb + ": cannot read mesh"),
                                   ::testing::Not(HasSubstr("not read within")))));

  // A name without a reader is refused naming the extension.
  Write(dir / "box.dat", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const std::string dat = (dir / "box.dat").string();
  EXPECT_THAT([&] { LoadFile(dat); }, ::testing::ThrowsMessage<std::runtime_error>(::testing::AllOf(
                                          HasSubstr(dat), HasSubstr("extension '.dat'"),
                                          HasSubstr(".obj"))));
  // The same bytes named for what they are load.
  fs::copy_file(dat, dir / "box.off");
  EXPECT_EQ(VertexCount(LoadFile((dir / "box.off").string())), 3u);

  // assimp's clusterfuzz case (it begins "Caligari", but its guess was OBJ), named
  // .obj: read, and its vertices at 1.1e14 m refused.
  const fs::path renamed = dir / "clusterfuzz.obj";
  fs::copy_file(kData + "bad/fuzzer_data/clusterfuzz-testcase-minimized-assimp_fuzzer-4751812606885888", renamed);
  EXPECT_THAT([&] { LoadFile(renamed.string()); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("kMaxWorldCoordinate_m")));
  fs::remove_all(dir);
}

/// A binary glTF's declared lengths are compared with the file before assimp
/// allocates the first chunk: a 1.7 GB chunk declared in 100 bytes took assimp
/// 8 s and 1.7 GB to refuse.
TEST(MeshFile, GlbDeclaringMoreBytesThanItHasIsRefused) {
  const fs::path dir = TempDir("glb_lengths");
  const auto le32 = [](std::uint32_t v) {
    std::string b(4, '\0');
    for (int i = 0; i < 4; ++i) b[i] = static_cast<char>((v >> (8 * i)) & 0xff);
    return b;
  };
  const std::string json = R"({"asset":{"version":"2.0"}})";
  const std::string body = le32(static_cast<std::uint32_t>(json.size())) + "JSON" + json;
  const std::map<std::string, std::pair<std::string, std::string>> cases = {
      {"long.glb", {"glTF" + le32(2) + le32(4696) + body, "a length of 4696 bytes"}},
      {"chunk.glb",
       {"glTF" + le32(2) + le32(static_cast<std::uint32_t>(12 + body.size())) + le32(0x65e60570) +
            "JSON" + json,
        "a first chunk of 1709573488 bytes"}},
  };
  for (const auto& [name, file_and_what] : cases) {
    Write(dir / name, file_and_what.first);
    const std::string path = (dir / name).string();
    EXPECT_THAT([&] { LoadFile(path); },
                ::testing::ThrowsMessage<std::runtime_error>(::testing::AllOf(
                    HasSubstr(path), HasSubstr(file_and_what.second),
                    HasSubstr("the file has only " + std::to_string(file_and_what.first.size())))));
  }
  fs::remove_all(dir);
}

/// An embedded texture that does not decode is one line of ours, not libpng's
/// too (found by fuzz_mesh: "libpng error: IDAT: invalid code" on stderr).
TEST(MeshFile, BrokenEmbeddedTextureIsOurLineAlone) {
  std::ifstream in(kData + "BoxTextured-glTF-Binary/BoxTextured.glb", std::ios::binary);
  std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t png = glb.find("IDAT");
  ASSERT_NE(png, std::string::npos);
  for (std::size_t i = png + 8; i < png + 40 && i < glb.size(); ++i) glb[i] = '\x5a';
  const fs::path dir = TempDir("broken_png");
  Write(dir / "box.glb", glb);
  const std::string path = (dir / "box.glb").string();
  ::testing::internal::CaptureStderr();
  EXPECT_THAT([&] { LoadFile(path); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  ::testing::AllOf(HasSubstr(path), HasSubstr("embedded texture cannot be decoded"))));
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  fs::remove_all(dir);
}

/// The importer's default deadline: 20 s for a small file (within the 30 s a
/// user should wait for a refusal), 1 s more per MiB.
TEST(MeshFile, ImporterDeadlineGrowsWithTheFile) {
  EXPECT_DOUBLE_EQ(ImporterDeadline_s(0), 20.0);
  EXPECT_DOUBLE_EQ(ImporterDeadline_s(53), 21.0);
  EXPECT_DOUBLE_EQ(ImporterDeadline_s(250u << 20), 270.0);
  EXPECT_DOUBLE_EQ(ImporterDeadline_s((250u << 20) + 1), 271.0);
  EXPECT_EQ(LoadOptions{}.importer_timeout_s, 0.0);  // the default is this rule
}

TEST(MeshFile, MissingFileNamesIt) {
  EXPECT_THAT([] { LoadFile("/nonexistent/dir/thing.obj"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("/nonexistent/dir/thing.obj")));
}

/// Every file of assimp's malformed corpus (copied to data/meshes/bad/): the
/// broken ones fail with one line naming the file (and the reason), the ones
/// assimp repairs (a missing material, a missing final newline, bad normals,
/// some indices out of range dropped) load into a scene Embree accepts. Never a
/// crash, never another exception type, never a hang (OutOfMemory.off declares
/// 3.5e11 vertices).
TEST(MeshFile, BadCorpusFailsCleanlyNamingTheFile) {
  const std::map<std::string, std::string> must_throw = {
      {"invalid/empty.obj", "too small"},
      {"invalid/malformed.obj", "face index"},
      {"invalid/OutOfMemory.off", "declares"},
      {"glTF2/IndexOutOfRange/AllIndicesOutOfRange.gltf", "no faces"},
      {"glTF2/issue_3269/texcoord_crash.gltf", "TEXCOORD_1"},
      {"glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", ""},
      {"glTF2/RecursiveNodes/RecursiveNodes.gltf", "recursive"},
      {"glTF2/MissingBin/BoxTextured.gltf", "BoxTextured0.bin"},
      {"OBJ/point_cloud.obj", "no faces"},
      {"OBJ/box_UTF16BE.obj", ""},
      // No extension: read as nothing (MeshFile.ReadAsWhatTheNameSays).
      {"fuzzer_data/clusterfuzz-testcase-minimized-assimp_fuzzer-4751812606885888",
       "no mesh reader for the extension ''"},
  };
  const std::set<std::string> must_load = {
      "invalid/malformed2.obj",
      "glTF2/BoxBadNormals-glTF-Binary/BoxBadNormals.glb",
      "glTF2/IndexOutOfRange/IndexOutOfRange.gltf",
      "OBJ/box_without_lineending.obj",
      "OBJ/empty_mat.obj",
  };
  std::size_t seen = 0;
  for (const auto& entry : fs::recursive_directory_iterator(kData + "bad")) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = entry.path().extension().string();
    if (ext == ".bin" || ext == ".mtl" || ext == ".txt") continue;  // companions, not meshes
    const std::string path = entry.path().string();
    const std::string rel = fs::relative(entry.path(), kData + "bad").string();
    ++seen;
    const bool expect_throw = must_throw.count(rel) > 0;
    EXPECT_TRUE(expect_throw || must_load.count(rel)) << "unclassified corpus file " << rel;
    try {
      const World w = LoadFile(path);
      const render::Scene scene(w.meshes, w.materials);  // must be valid if it loaded
      EXPECT_FALSE(expect_throw) << rel << " loaded";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_TRUE(expect_throw) << rel << ": " << msg;
      EXPECT_THAT(msg, HasSubstr(path));
      if (expect_throw) {
        EXPECT_THAT(msg, HasSubstr(must_throw.at(rel)));
      }
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    } catch (const std::exception& e) {
      ADD_FAILURE() << path << ": wrong exception type: " << e.what();
    }
  }
  EXPECT_EQ(seen, must_throw.size() + must_load.size());
}

/// The importer runs in a child process by default: what comes back through
/// the pipe is the world the importer makes in this process, bit for bit, and
/// materials that shared a texture image still share one.
TEST(MeshFile, ImporterInAChildProcessGivesTheSameWorldAsInProcess) {
  for (const char* file : {"spider_obj/spider.obj", "BoxTextured-glTF-Binary/BoxTextured.glb",
                           "spot/spot_triangulated.obj"}) {
    SCOPED_TRACE(file);
    World before;
    before.meshes.resize(1);  // material indices continue after a world's own
    before.materials.resize(2);
    before.meshes[0].triangles.resize(5);
    World isolated = before, local = before;
    AppendMeshFile(kData + file, Eigen::Affine3d::Identity(), UpAxis::kAuto, {}, isolated.meshes,
                   isolated.materials);
    AppendMeshFile(kData + file, Eigen::Affine3d::Identity(), UpAxis::kAuto,
                   LoadOptions{.isolate_importer = false}, local.meshes, local.materials);
    ASSERT_EQ(isolated.meshes.size(), local.meshes.size());
    ASSERT_GT(isolated.meshes.size(), 1u);
    for (std::size_t i = 0; i < local.meshes.size(); ++i) {
      const auto &a = isolated.meshes[i], &b = local.meshes[i];
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.positions_W, b.positions_W);
      EXPECT_EQ(a.triangles, b.triangles);
      EXPECT_EQ(a.uvs, b.uvs);
      EXPECT_EQ(a.material, b.material);
    }
    ASSERT_EQ(isolated.materials.size(), local.materials.size());
    for (std::size_t i = 0; i < local.materials.size(); ++i) {
      const auto &a = isolated.materials[i], &b = local.materials[i];
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.albedo_rgb, b.albedo_rgb);
      EXPECT_EQ(a.textureless, b.textureless);
      EXPECT_EQ(a.texture_source, b.texture_source);
      ASSERT_EQ(bool(a.texture), bool(b.texture));
      if (a.texture) {
        EXPECT_TRUE(SameImage(*a.texture, *b.texture));
      }
      for (std::size_t j = 0; j < i; ++j) {
        const auto &a2 = isolated.materials[j], &b2 = local.materials[j];
        if (b.texture && b.texture == b2.texture) {
          EXPECT_EQ(a.texture, a2.texture);
        }
      }
    }
  }
}

TEST(MeshFile, TriangleBudgetCountsTheWorldBeforeTheFileInTheChildToo) {
  World w;
  w.meshes.resize(1);
  w.meshes[0].triangles.resize(kMaxWorldTriangles);
  EXPECT_THAT([&] {
    AppendMeshFile(kData + "spot/spot_triangulated.obj", Eigen::Affine3d::Identity(),
                   UpAxis::kAuto, {}, w.meshes, w.materials);
  }, ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("kMaxWorldTriangles")));
}

}  // namespace
}  // namespace wallflow::worlds
