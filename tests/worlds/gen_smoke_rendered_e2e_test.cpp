// CI smoke test of issue 13: a few generated worlds (development seeds) flown
// 30 s on the rendered sensor at the defaults must not touch a wall.
//
// DISABLED: today's defaults do not pass it. Measured on the test seeds
// (docs/generalization.md): over the 40 rendered flights of gen:rooms:1001-1030
// and gen:halls:1001-1010 the first contact came after 1.9-80 s (median 15 s),
// within 30 s in 32 of them, and none was contact-free in 5 min. Enable it (drop the
// DISABLED_ prefix) when the controller work of issue 13 makes it pass.

#include "tests/apps/cli_harness.h"

namespace wallflow::testing {
namespace {

class GenSmoke : public CliTest {};

TEST_F(GenSmoke, DISABLED_RenderedThirtySecondsWithoutContact) {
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
