// YAML scenes (schema in docs/worlds.md): primitives, transforms, material
// overrides, included files and built-ins, and errors that name file and line.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "tests/worlds/scene_files.h"
#include "control/frames.h"
#include "render/scene.h"
#include "worlds/world.h"

namespace wallflow::worlds {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

// Vertices pass through one double transform and float storage.
constexpr double kPosTol_m = 1e-5;

class YamlScene : public testing::SceneFiles {
 protected:
  YamlScene() : SceneFiles("wallflow_yaml_test_") {}
  /// Expects LoadWorld(path) to throw a message containing "path:line:" and `what`.
  void ExpectError(const std::string& path, int line, const std::string& what) {
    EXPECT_THAT([&] { LoadWorld(path); },
                ::testing::ThrowsMessage<std::runtime_error>(
                    AllOf(HasSubstr(path + ":" + std::to_string(line) + ":"), HasSubstr(what))));
  }
};

TEST_F(YamlScene, PrimitivesTransformsAndMaterials) {
  Write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  cv::Mat tex(2, 2, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(cv::imwrite((dir_ / "t.png").string(), tex));
  const std::string path = Write("scene.yaml", R"(
name: test_scene
start: {position: [1, 2, 1.5], yaw_deg: 90}
meshes:
  - name: crate
    box: {size: [2, 4, 6]}
    transform: {translation: [10, 0, 3], rotation_deg: [0, 0, 90]}
    material: {albedo: [0.1, 0.2, 0.3], procedural: {feature_size_m: 0.3, seed: 42}}
  - name: w
    wall: {from: [0, 0], to: [10, 0], height: 2.5, textureless_sections: [[2, 5]]}
  - name: tri
    file: tri.obj
    up_axis: z
    transform: {translation: [0, 0, 1], scale: 2}
    material: {texture: t.png}
  - name: floor
    quad: {size: [4, 6]}
    material: {textureless: true}
)");
  const World w = LoadWorld(path);
  EXPECT_EQ(w.name, "test_scene");
  EXPECT_NEAR(w.start.p_WB.y(), 2.0, 0.0);
  EXPECT_NEAR(w.start.yaw_rad, kPi / 2, 1e-12);
  const render::Scene scene(w.meshes, w.materials);
  std::map<std::string, const render::Mesh*> by_name;
  for (const auto& m : w.meshes) by_name[m.name] = &m;

  // Box 2 x 4 x 6 yawed by 90 deg about z then moved to (10, 0, 3): it spans
  // x in [8, 12], y in [-1, 1], z in [0, 6].
  ASSERT_TRUE(by_name.count("crate"));
  Eigen::AlignedBox3f box;
  for (const auto& p : by_name["crate"]->positions_W) box.extend(p);
  EXPECT_LT((box.min() - Eigen::Vector3f(8, -1, 0)).norm(), kPosTol_m);
  EXPECT_LT((box.max() - Eigen::Vector3f(12, 1, 6)).norm(), kPosTol_m);
  const auto& crate = w.materials.at(by_name["crate"]->material);
  EXPECT_TRUE(crate.procedural.enabled);
  EXPECT_EQ(crate.procedural.seed, 42u);
  EXPECT_NEAR(crate.procedural.feature_size_m, 0.3, 1e-12);
  EXPECT_NEAR(crate.albedo_rgb.z(), 0.3f, 1e-6);
  // Ray from the origin side: the crate's face x = 8 at range 8 - 0 from (0, 0, 3).
  const auto hit = scene.Intersect({0, 0.5, 3}, {1, 0, 0});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->range_m, 8.0, 1e-4);

  // The wall's textureless section is its own mesh, textureless material.
  ASSERT_TRUE(by_name.count("w/textureless0"));
  EXPECT_TRUE(w.materials.at(by_name["w/textureless0"]->material).textureless);
  EXPECT_FALSE(w.materials.at(by_name["w"]->material).textureless);
  const auto blank = scene.Intersect({3.5, -1, 1}, {0, 1, 0});
  ASSERT_TRUE(blank);
  EXPECT_TRUE(scene.material_of(blank->mesh).textureless);
  EXPECT_NEAR(blank->range_m, 1.0, 1e-5);

  // The file mesh: scaled by 2 and lifted by 1 m; texture bound by the YAML.
  const render::Mesh* tri = nullptr;
  for (const auto& m : w.meshes) {
    if (m.name.find("tri.obj") != std::string::npos) tri = &m;
  }
  ASSERT_TRUE(tri);
  Eigen::AlignedBox3f tb;
  for (const auto& p : tri->positions_W) tb.extend(p);
  EXPECT_LT((tb.max() - Eigen::Vector3f(2, 2, 1)).norm(), kPosTol_m);
  const auto& tri_mat = w.materials.at(tri->material);
  ASSERT_TRUE(tri_mat.texture);
  EXPECT_EQ(tri_mat.texture->at<cv::Vec3b>(0, 0), cv::Vec3b(1, 2, 3));

  ASSERT_TRUE(by_name.count("floor"));
  const auto& floor = w.materials.at(by_name["floor"]->material);
  EXPECT_TRUE(floor.textureless);
  EXPECT_FALSE(floor.procedural.enabled);
}

TEST_F(YamlScene, BuiltinIncludeKeepsItsStartUnderTheTransform) {
  const std::string path = Write("inc.yaml", R"(meshes:
  - builtin: long_wall
    transform: {translation: [0, 5, 0], rotation_deg: [0, 0, 90]}
)");
  const World w = LoadWorld(path);
  // long_wall starts at (-50, -1, 1) heading +x; rotated 90 deg and moved by
  // (0, 5, 0): (1, -50 + 5, 1) heading +y.
  EXPECT_LT((w.start.p_WB - Eigen::Vector3d(1, -45, 1)).norm(), 1e-9);
  EXPECT_NEAR(w.start.yaw_rad, kPi / 2, 1e-12);
  const render::Scene scene(w.meshes, w.materials);
  EXPECT_NEAR(scene.Clearance(w.start.p_WB), 1.0, 1e-4);
}

TEST_F(YamlScene, ErrorsNameFileAndLine) {
  ExpectError(Write("a.yaml", "meshes:\n  - box: {size: [1, 1, 1]}\n    colour: red\n"), 3,
              "unknown key 'colour'");
  ExpectError(Write("b.yaml", "meshes:\n  - box: {size: [1, -2, 1]}\n"), 2, "size must be > 0");
  ExpectError(Write("c.yaml", "meshes:\n  - box: {size: [1, one, 1]}\n"), 2, "'one'");
  ExpectError(Write("d.yaml", "meshes:\n\n  - file: missing.obj\n"), 3, "missing.obj");
  ExpectError(Write("e.yaml", "meshes: [\n  {box: {size: [1,1,1]}\n"), 3, "");  // unclosed
  ExpectError(Write("f.yaml", "meshes:\n  - builtin: atlantis\n"), 2, "corner_room");
  ExpectError(Write("g.yaml", "meshes:\n  - wall: {from: [0, 0], to: [4, 0],\n"
                              "            textureless_sections: [[3, 9]]}\n"),
              2, "textureless section");
  ExpectError(Write("h.yaml", "meshes:\n  - quad: {size: [1, 1]}\n"
                              "    material: {texture: nope.png}\n"),
              3, "nope.png");
  ExpectError(Write("i.yaml", "meshes:\n  - quad: {size: [1, 1]}\n    box: {size: [1, 1, 1]}\n"),
              2, "exactly one");
  ExpectError(Write("j.yaml", "name: x\n"), 1, "meshes");
  ExpectError(Write("k.yaml", "meshes:\n  - box: {size: [1, 1, 1]}\nstart: {yaw_deg: .nan}\n"), 3,
              "position");
  ExpectError(Write("l.yaml", "meshes:\n  - box: {size: [1, 1, .inf]}\n"), 2, "finite");
}

TEST_F(YamlScene, MissingTextureAllowedRendersFlat) {
  const std::string path =
      Write("m.yaml", "meshes:\n  - quad: {size: [1, 1]}\n    material: {texture: nope.png}\n");
  ::testing::internal::CaptureStderr();
  const World w = LoadWorld(path, LoadOptions{.allow_missing_textures = true});
  EXPECT_THAT(::testing::internal::GetCapturedStderr(), HasSubstr("nope.png"));
  EXPECT_FALSE(w.materials.at(w.meshes.at(0).material).texture);
}

TEST(YamlExamples, EveryExampleInDataWorldsLoads) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(std::string(WALLFLOW_SOURCE_DIR) + "/data/worlds")) {
    if (e.path().extension() != ".yaml") continue;
    ++n;
    SCOPED_TRACE(e.path().string());
    const World w = LoadWorld(e.path().string());
    const render::Scene scene(w.meshes, w.materials);
    EXPECT_GT(scene.Clearance(w.start.p_WB), 0.5);
  }
  EXPECT_GE(n, 1);
}

}  // namespace
}  // namespace wallflow::worlds
