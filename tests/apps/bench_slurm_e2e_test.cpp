// `wallflow bench --slurm-dry-run`: the job array's and the merge job's scripts,
// run here by bash as Slurm would run them (each array task with its
// SLURM_ARRAY_TASK_ID, then the merge), give the local run's results; the
// options reach the #SBATCH lines; bad combinations fail before anything is written.
#include "tests/apps/bench_compare.h"
#include "tests/apps/cli_harness.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;

/// Five runs of 5 s on the ideal sensor (an odd count, so three shards are uneven).
constexpr const char* kSweep =
    "fixed: {sensor: ideal, duration: 5s, no-map: true}\n"
    "vary:\n"
    "  world: [corridor]\n"
    "  seed: 1..5\n";

class BenchSlurmE2E : public CliTest {
 protected:
  int Bash(const std::string& script, const std::string& env) const {
    const std::string cmd = env + " bash '" + script + "' > '" + Out("bash.log") + "' 2>&1 < /dev/null";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
};

TEST_F(BenchSlurmE2E, ScriptsRunByBashGiveTheLocalResults) {
  const std::string sweep = Write("sweep.yaml", kSweep);
  const CliResult dry = Run("bench '" + sweep + "' --slurm-dry-run --slurm-shards 3 --cpus-per-task 2 "
                            "--partition short --time 0:10:00 --sbatch-arg=--account=lab --out '" +
                            Out("slurm") + "'");
  ASSERT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_THAT(dry.out, HasSubstr("3 shards of 5 runs"));
  const std::string shards = Slurp(dir_ / "slurm" / "slurm" / "shards.sbatch");
  for (const char* line : {"#SBATCH --array=0-2\n", "#SBATCH --cpus-per-task=2\n",
                           "#SBATCH --partition=short\n", "#SBATCH --time=0:10:00\n",
                           "#SBATCH --account=lab\n"}) {
    EXPECT_THAT(shards, HasSubstr(line));
  }
  EXPECT_THAT(Slurp(dir_ / "slurm" / "slurm" / "submit.sh"), HasSubstr("--dependency=afterok:"));
  EXPECT_FALSE(fs::exists(dir_ / "slurm" / "results.jsonl")) << "a dry run runs nothing";

  for (int task = 0; task < 3; ++task) {
    ASSERT_EQ(Bash(Out("slurm/slurm/shards.sbatch"), "SLURM_ARRAY_TASK_ID=" + std::to_string(task)), 0)
        << Slurp(dir_ / "bash.log");
    EXPECT_EQ(ReadResultsJsonl(dir_ / "slurm" / "shards" / std::to_string(task) / "results.jsonl").size(),
              task < 2 ? 2u : 1u) << "shard " << task << " holds runs task, task + 3, ...";
  }
  ASSERT_EQ(Bash(Out("slurm/slurm/merge.sbatch"), ""), 0) << Slurp(dir_ / "bash.log");

  const CliResult local = Run("bench '" + sweep + "' --jobs 2 --out '" + Out("local") + "'");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  ExpectSameResults(ReadResultsJsonl(dir_ / "slurm" / "results.jsonl"),
                    ReadResultsJsonl(dir_ / "local" / "results.jsonl"));
}

TEST_F(BenchSlurmE2E, BadCombinationsFailBeforeWritingAnything) {
  const std::string sweep = Write("sweep.yaml", kSweep);
  struct Case {
    std::string args, message;
  };
  for (const Case& c : {Case{"--slurm-dry-run --wait", "--wait: nothing is submitted"},
                        Case{"--slurm-dry-run --slurm-shards 6", "6 shards for 5 runs"},
                        Case{"--slurm-dry-run --shard 0/2", "--slurm: shards and the merge"},
                        Case{"--wait", "--wait: only with --slurm"}}) {
    ExpectFailure("bench '" + sweep + "' " + c.args, {c.message});
  }
}

}  // namespace
}  // namespace wallflow::testing
