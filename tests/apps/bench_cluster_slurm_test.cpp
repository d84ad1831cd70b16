// `wallflow bench --slurm --wait` through a real Slurm scheduler (./run
// slurm-up starts a single-node one): the merged results equal a local run's of
// the same sweep, field by field but for the wall-clock fields. Skipped when no
// Slurm answers, unless WALLFLOW_REQUIRE_SLURM=1 (.ci/run sets it): then it fails.
#include <cstdlib>

#include "tests/apps/bench_compare.h"
#include "tests/apps/cli_harness.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;

/// Six runs of 20 s on the ideal sensor in two worlds.
constexpr const char* kSweep =
    "fixed: {sensor: ideal, duration: 20s, no-map: true}\n"
    "vary:\n"
    "  world: [corner_room, gaps]\n"
    "  seed: 1..3\n";

/// Whether a Slurm controller answers and has a node that can take jobs.
bool SlurmIsUp(std::string* why) {
  const int status = std::system("timeout 20 sinfo -h -o %T 2>/dev/null | grep -qE 'idle|mixed|allocated'");
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return true;
  *why = "no Slurm controller with a usable node answers sinfo (./run slurm-up starts one here)";
  return false;
}

class BenchSlurm : public CliTest {};

TEST_F(BenchSlurm, MergedResultsThroughTheSchedulerEqualALocalRun) {
  std::string why;
  if (!SlurmIsUp(&why)) {
    const char* require = std::getenv("WALLFLOW_REQUIRE_SLURM");
    if (require != nullptr && std::string(require) == "1") FAIL() << why;
    GTEST_SKIP() << why;
  }
  // Slurm's jobs may run on another node: the scratch folder must be one they see.
  // Here (one node) the system's temporary folder is.
  const std::string sweep = Write("sweep.yaml", kSweep);
  const CliResult cluster = Run("bench '" + sweep + "' --slurm --wait --slurm-shards 4 --time 0:10:00 --out '" +
                                Out("cluster") + "'");
  ASSERT_EQ(cluster.exit_code, 0) << cluster.err << cluster.out
                                   << Slurp(dir_ / "cluster" / "slurm" / "merge.log");
  EXPECT_THAT(cluster.out, HasSubstr("submitted job array"));
  EXPECT_THAT(cluster.out, HasSubstr("merged: " + Out("cluster") + "/report.md"));
  for (int task = 0; task < 4; ++task) {
    EXPECT_TRUE(fs::is_regular_file(dir_ / "cluster" / "shards" / std::to_string(task) / "results.jsonl"))
        << "array task " << task;
  }
  const CliResult local = Run("bench '" + sweep + "' --jobs 2 --out '" + Out("local") + "'");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  ExpectSameResults(ReadResultsJsonl(dir_ / "cluster" / "results.jsonl"),
                    ReadResultsJsonl(dir_ / "local" / "results.jsonl"));
}

}  // namespace
}  // namespace wallflow::testing
