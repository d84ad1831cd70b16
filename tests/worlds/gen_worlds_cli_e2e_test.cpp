// `wallflow worlds` and `--world gen:FAMILY:SEED` end to end: the files are
// written, read back by the project's loader (assimp for the OBJ), the same
// bytes for the same seed, and bad families and seeds fail with one line.

#include <opencv2/imgcodecs.hpp>

#include "tests/apps/cli_harness.h"
#include "worlds/gen_worlds.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;

class WorldsCli : public CliTest {};

TEST_F(WorldsCli, WritesFilesThatLoadBackAsTheGeneratedWorld) {
  const fs::path out = dir_ / "rooms4";
  const CliResult r = Run("worlds --family rooms --seed 4 --out '" + out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f :
       {"world.yaml", "world.obj", "world.mtl", "walls.csv", "world.json", "top.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  }
  EXPECT_FALSE(cv::imread((out / "top.png").string()).empty());
  const worlds::World back = worlds::LoadWorld((out / "world.yaml").string());
  const worlds::World gen = worlds::GenerateWorld("rooms", 4);
  std::size_t a = 0, b = 0;
  for (const auto& m : gen.meshes) a += m.triangles.size();
  for (const auto& m : back.meshes) b += m.triangles.size();
  EXPECT_EQ(a, b);
  EXPECT_NEAR((back.start.p_WB - gen.start.p_WB).norm(), 0.0, 1e-6);
  // walls.csv: one header and one line per slice segment, all finite numbers.
  EXPECT_GT(CountLines(Slurp(out / "walls.csv")), 6u);
}

TEST_F(WorldsCli, SameSeedSameBytes) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  ASSERT_EQ(Run("worlds --family halls --seed 9 --out '" + a.string() + "'").exit_code, 0);
  ASSERT_EQ(Run("worlds --family halls --seed 9 --out '" + b.string() + "'").exit_code, 0);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file() || e.path().extension() == ".png") continue;  // PNG: zlib may vary
    const fs::path rel = fs::relative(e.path(), a);
    EXPECT_EQ(Slurp(e.path()), Slurp(b / rel)) << rel;
    ++files;
  }
  EXPECT_GE(files, 5);
}

TEST_F(WorldsCli, ThreeDFamiliesGetAnElevationMap) {
  const fs::path out = dir_ / "hills";
  ASSERT_EQ(Run("worlds --family hills --seed 2 --out '" + out.string() + "'").exit_code, 0);
  EXPECT_FALSE(cv::imread((out / "elevation.png").string()).empty());
  EXPECT_THAT(Slurp(out / "world.yaml"), HasSubstr("is_3d: true"));
}

TEST_F(WorldsCli, BadFamilyOrSeedFailsWithOneLine) {
  ExpectFailure("worlds --family forest --seed 1", {"--family", "forest"});
  ExpectFailure("worlds --family rooms --seed abc", {"--seed", "abc"});
  ExpectFailure("worlds --family rooms --seed 4294967296", {"--seed", "4294967296"});
  ExpectFailure("worlds --family rooms --seed -1", {"--seed"});
  ExpectFailure("worlds --seed 1", {"--family"});
  ExpectFailure("worlds --family rooms", {"--seed"});
  ExpectFailure("sim --world gen:forest:1 --duration 1s", {"gen:forest:1", "forest"});
  ExpectFailure("sim --world gen:rooms:x --duration 1s", {"gen:rooms:x", "seed"});
}

TEST_F(WorldsCli, SimFliesAGeneratedWorld) {
  const fs::path out = dir_ / "sim";
  const CliResult r =
      Run("sim --world gen:rooms:4 --sensor ideal --duration 2s --no-progress --out '" +
          out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(Slurp(out / "summary.json"), HasSubstr("\"world\": \"gen:rooms:4\""));
}

}  // namespace
}  // namespace wallflow::testing
