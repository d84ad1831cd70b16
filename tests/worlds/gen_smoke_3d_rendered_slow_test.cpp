// CI smoke test of issue 13 in 3D: generated worlds (development seeds) flown 30 s
// with both laws on the rendered sphere sensor at the defaults must not touch a
// surface. A regression guard, not the benchmark: on the test seeds
// (docs/generalization.md) 2 of 11 rendered flights were contact-free for 2 minutes
// and the others touched after 20-108 s. Minimum clearances here: 0.57, 0.55 and
// 0.92 m against the 0.2 m radius. Labelled slow (about 5 s a flight here, ten
// times that under the sanitizers, whose run leaves it out).

#include "tests/apps/cli_harness.h"

namespace wallflow::testing {
namespace {

class GenSmoke3D : public CliTest {};

TEST_F(GenSmoke3D, RenderedThirtySecondsWithoutContact) {
  int k = 0;
  for (const char* world : {"gen:canyons:1", "gen:canyons:2", "gen:hills:1"}) {
    const fs::path out = dir_ / ("smoke3d" + std::to_string(k++));
    const CliResult r = Run(std::string("sim --controller 3d --laws both --world ") + world +
                            " --sensor rendered --duration 30s --no-progress --no-map --out '" +
                            out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(Slurp(out / "summary.json"), ::testing::HasSubstr("\"collisions\": 0,")) << world;
  }
}

}  // namespace
}  // namespace wallflow::testing
