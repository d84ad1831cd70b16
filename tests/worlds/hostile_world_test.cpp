// Worlds a careless or hostile user can write: each must fail with one line
// naming the file and the limit, before it exhausts memory or reaches code
// that crashes on it; and scenes of many small objects must share textures.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "tests/worlds/scene_files.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "worlds/limits.h"
#include "worlds/world.h"

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

class HostileWorld : public testing::SceneFiles {
 protected:
  HostileWorld() : SceneFiles("wallflow_hostile_") {}
  /// LoadWorld(path) throws a message containing `where` (the path, or path:line:) and `what`.
  void ExpectError(const std::string& path, const std::string& what, const std::string& where = "") {
    EXPECT_THAT([&] { LoadWorld(path); },
                ::testing::ThrowsMessage<std::runtime_error>(
                    AllOf(HasSubstr(where.empty() ? path : where), HasSubstr(what))));
  }
};

TEST_F(HostileWorld, AllZeroPlyIsRefusedBeforeAssimpReadsIt) {
  const std::string path = Write("zero.ply", std::string(1 << 20, '\0'));
  ExpectError(path, "not a PLY file");
}

TEST_F(HostileWorld, PlyHeaderWithoutEndIsRefusedBeforeAssimpSpinsOnIt) {
  // A fuzzer finding (tests/fuzz/corpus/mesh/ply_without_end_header, whose first
  // byte is fuzz_mesh's extension selector): assimp never returned on it.
  const std::string path = Write("noend.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nend_hmader\n0 0 0\n1 0 0\n0 1 0\n");
  ExpectError(path, "no end_header");
}

TEST_F(HostileWorld, PlyElementCountThatIsNotAWholeNumberIsRefused) {
  // A fuzzer finding (3 KB, assimp took 12 s to refuse it): "element NAME COUNT"
  // with a count that is not a whole number.
  const std::string path = Write("frac.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                 "element 770136 2.802455 0.000002\nend_header\n0\n");
  ExpectError(path, "element '770136' count '2.802455' is not a whole number",
              path + ": PLY header line 5");
}

TEST_F(HostileWorld, PlyElementWithoutACountIsRefusedBeforeAssimpGrowsOnIt) {
  // A fuzzer finding (tests/fuzz/corpus/mesh/ply_element_without_count): on this
  // header assimp 5.2 grew past 5 GB until the importer's deadline (21 s) stopped it.
  const std::string path = Write("nocount.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement 500370136\n"
                                 "end_header\n0 0 0\n1 0 0\n0 1 0\n");
  ExpectError(path, "an element needs a name and a count", path + ": PLY header line 7");
}

TEST_F(HostileWorld, PlyEndHeaderGluedToOtherBytesIsRefusedBeforeAssimpSpinsOnIt) {
  // A fuzzer finding (tests/fuzz/corpus/mesh/ply_end_header_glued): assimp does
  // not take "end_header\x06..." for the end of the header and never returns.
  const std::string path = Write("glued.ply",
                                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                 "end_header\x06" "0 0{ 0\n1 0 0\n");
  ExpectError(path, "'end_header' must stand alone", path + ": PLY header line 5");
}

TEST_F(HostileWorld, PlyEndHeaderWithBlanksAroundItStillLoads) {
  for (const char* end : {"end_header\n", " end_header \n", "end_header\r\n"}) {
    const std::string path = Write("blanks.ply",
                                   std::string("ply\nformat ascii 1.0\nelement vertex 3\n"
                                               "property float x\nproperty float y\nproperty float z\n"
                                               "element face 1\nproperty list uchar int vertex_indices\n") +
                                       end + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    EXPECT_NO_THROW(LoadWorld(path)) << end;
  }
}

TEST_F(HostileWorld, TriangleLimitIsTheOptionsWhenGiven) {
  // A box is 12 triangles: a limit of 11 refuses it and names the option that
  // set it, 12 admits it; the default limit admits it too.
  const std::string yaml = Write("box.yaml", "meshes:\n  - box: {size: [1, 1, 1]}\n");
  EXPECT_THAT([&] { LoadWorld(yaml, {.max_triangles = 11}); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr("12 triangles"), HasSubstr("limit of 11"), HasSubstr("--max-triangles"))));
  EXPECT_NO_THROW(LoadWorld(yaml, {.max_triangles = 12}));
  EXPECT_NO_THROW(LoadWorld(yaml));
  // Mesh files are counted in the importer's child process against the same limit.
  const std::string obj = Write("two.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n");
  EXPECT_THAT([&] { LoadWorld(obj, {.max_triangles = 1}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("limit of 1 ")));
  EXPECT_EQ(LoadWorld(obj, {.max_triangles = 2}).meshes.at(0).triangles.size(), 2u);
  // Built-in and generated worlds are held to the limit as well.
  EXPECT_THAT([&] { LoadWorld("corner_room", {.max_triangles = 1}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("corner_room")));
  EXPECT_THAT([&] { LoadWorld("gen:rooms:1", {.max_triangles = 1}); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("gen:rooms:1")));
  EXPECT_THROW(LoadWorld(yaml, {.max_triangles = kMaxTrianglesOverride + 1}), std::runtime_error);
}

TEST_F(HostileWorld, FeatureSizeOutsideThePhysicalRangeNamesTheLimit) {
  for (const char* size : {"1e-9", "5e3"}) {
    const std::string path = Write("f.yaml", std::string("meshes:\n  - box: {size: [1, 1, 1]}\n"
                                                        "    material: {procedural: {feature_size_m: ") +
                                                size + "}}\n");
    ExpectError(path, "kMinFeatureSize_m", path + ":3:");
  }
}

TEST_F(HostileWorld, HugeQuadIsRefusedBeforeItIsTessellated) {
  const std::string path = Write("q.yaml", "meshes:\n  - quad: {size: [1e8, 1e8]}\n");
  ExpectError(path, "kMaxWorldTriangles", path + ":2:");
}

TEST_F(HostileWorld, VerticesBeyondTheWorldExtentNameTheLimit) {
  const std::string path = Write("far.yaml",
                                 "meshes:\n  - box: {size: [1, 1, 1]}\n"
                                 "    transform: {translation: [2e5, 0, 0]}\n");
  ExpectError(path, "kMaxWorldCoordinate_m");
  const std::string start = Write("start.yaml",
                                  "start: {position: [0, 1e300, 1]}\nmeshes:\n  - box: {size: [1, 1, 1]}\n");
  ExpectError(start, "kMaxWorldCoordinate_m");
}

TEST_F(HostileWorld, QuadAndBoxBeyondTheWorldExtentAreRefusedBeforeTessellation) {
  // fuzz_scene's slowest inputs: quads 4.6e5 m long were tessellated (730,000
  // triangles each) before their vertices were refused. Their corners are
  // checked first now, through the entry's transform.
  const std::string quad = Write("q.yaml", "meshes:\n  - quad: {size: [455958, 73]}\n");
  ExpectError(quad, "quad reaches 227979 m from the origin", quad + ":2:");
  const std::string box = Write("b.yaml",
                                "meshes:\n  - box: {size: [1, 1, 1]}\n"
                                "    transform: {translation: [0, 0, 99999.7], rotation_deg: [45, 0, 0]}\n");
  ExpectError(box, "box reaches 100000 m", box + ":2:");
  // Scaled down into the extent, the same quad is a world.
  const World w = LoadWorld(Write("s.yaml", "meshes:\n  - quad: {size: [455958, 73]}\n"
                                            "    transform: {scale: 0.1}\n"));
  float reach = 0;
  for (const auto& m : w.meshes) {
    for (const auto& p : m.positions_W) reach = std::max(reach, p.cwiseAbs().maxCoeff());
  }
  EXPECT_NEAR(reach, 22797.9, 0.1);
}

TEST_F(HostileWorld, WallBeyondTheWorldExtentIsRefusedBeforeItsPanelsAreCounted) {
  // A fuzzer finding (tests/fuzz/corpus/scene/wall_beyond_extent): a 1.3e13 m wall needed
  // 2.6e12 panels, more than the int that counts them holds (UBSan: float-cast-overflow).
  const std::string path = Write("w.yaml", "meshes:\n  - wall: {from: [13111111111111, 0], to: [0, 0], height: 3}\n");
  ExpectError(path, "kMaxWorldCoordinate_m", path + ":2:");
}

TEST_F(HostileWorld, LoadingStopsWhenInterrupted) {
  std::ostringstream yaml;
  yaml << "meshes:\n";
  for (int i = 0; i < 50; ++i) yaml << "  - box: {size: [0.1, 0.1, 0.1]}\n";
  const std::string path = Write("many.yaml", yaml.str());
  int polls = 0;
  LoadOptions options;
  options.interrupted = [&polls] { return ++polls > 10; };
  EXPECT_THAT([&] { LoadWorld(path, options); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("interrupted while loading")));
  EXPECT_EQ(polls, 11);
}

TEST_F(HostileWorld, ManySmallObjectsShareOneProceduralTileAndOneImage) {
  cv::Mat tex(4, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  ASSERT_TRUE(cv::imwrite((dir_ / "t.png").string(), tex));
  std::ostringstream yaml;
  yaml << "meshes:\n";
  constexpr int kBoxes = 2000;
  for (int i = 0; i < kBoxes; ++i) {
    yaml << "  - box: {size: [0.1, 0.1, 0.1]}\n    transform: {translation: [" << (i % 50) * 0.3
         << ", " << (i / 50) * 0.3 << ", 1]}\n";
    if (i % 10 == 0) yaml << "    material: {texture: t.png}\n";
  }
  const World w = LoadWorld(Write("boxes.yaml", yaml.str()));
  ASSERT_EQ(w.meshes.size(), static_cast<std::size_t>(kBoxes));
  std::set<std::pair<double, std::uint32_t>> tiles;
  std::set<const cv::Mat*> images;
  for (const auto& m : w.materials) {
    if (m.procedural.enabled) tiles.emplace(m.procedural.feature_size_m, m.procedural.seed);
    if (m.texture) images.insert(m.texture.get());
  }
  EXPECT_EQ(tiles.size(), 1u);
  EXPECT_EQ(images.size(), 1u);
  // Sharing one tile, neighbouring entries still show different parts of it.
  EXPECT_NE(w.meshes[1].uvs[0], w.meshes[2].uvs[0]);
  EXPECT_NE(w.meshes[1].uvs[0].x() - w.meshes[2].uvs[0].x(),
            w.meshes[2].uvs[0].x() - w.meshes[3].uvs[0].x());
  // The renderer bakes the shared tile once; it renders every box.
  const render::Scene scene(w.meshes, w.materials);
  const render::Renderer renderer(scene, vision::CameraRig{vision::CameraModel::Parse("equirect:64x32")});
  EXPECT_EQ(renderer.Render(Eigen::Isometry3d::Identity()).grey.rows, 32);
}

TEST(WorldLimits, EveryBuiltinWorldIsWithinTheLimits) {
  for (const auto& name : BuiltinWorldNames()) {
    EXPECT_NO_THROW(CheckWorldLimits(MakeBuiltinWorld(name), name)) << name;
  }
}

}  // namespace
}  // namespace wallflow::worlds
