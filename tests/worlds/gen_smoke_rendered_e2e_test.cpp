// CI smoke test of issue 13: a few generated worlds (development seeds) flown
// 30 s on the rendered sensor at the defaults must not touch a wall. A regression
// guard, not the benchmark: on the test seeds (docs/generalization.md) the first
// contact of the 21 of 40 rendered flights that had one came after 6.9-264 s
// (median 53 s), within 30 s in 8 of them. Minimum clearances here: 0.62, 0.33 and
// 0.58 m against the 0.2 m radius.

#include "tests/apps/cli_harness.h"

namespace wallflow::testing {
namespace {

class GenSmoke : public CliTest {};

TEST_F(GenSmoke, RenderedThirtySecondsWithoutContact) {
  int k = 0;
  for (const char* world : {"gen:rooms:1", "gen:rooms:2", "gen:halls:1"}) {
    const fs::path out = dir_ / ("smoke" + std::to_string(k++));
    const CliResult r =
        Run(std::string("sim --world ") + world +
            " --sensor rendered --duration 30s --no-progress --out '" + out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(Slurp(out / "summary.json"), ::testing::HasSubstr("\"collisions\": 0,")) << world;
  }
}

}  // namespace
}  // namespace wallflow::testing
