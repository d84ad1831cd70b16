// `wallflow bench` end to end: a small sweep of ideal-sensor runs, checked
// against the same runs made directly with `wallflow sim`, across jobs, shards
// and a resume.
#include <nlohmann/json.hpp>

#include "tests/apps/cli_harness.h"

namespace wallflow::testing {
namespace {

using ::testing::HasSubstr;
using Json = nlohmann::ordered_json;

/// Four runs of 5 s: two noise levels x two seeds, in the corridor.
constexpr const char* kSweep =
    "fixed:\n"
    "  sensor: ideal\n"
    "  world: corridor\n"
    "  duration: 5s\n"
    "  no-map: true\n"
    "vary:\n"
    "  flow-noise-rel: [0, 0.3]\n"
    "  seed: 1..2\n"
    "plot: flow-noise-rel\n";

std::vector<Json> ReadJsonl(const fs::path& p) {
  std::vector<Json> out;
  std::istringstream in(Slurp(p));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(Json::parse(line));
  }
  return out;
}

/// The summary fields that are a function of the run's inputs (not of the wall clock).
Json Deterministic(const Json& summary) {
  Json d;
  for (const char* k : {"collisions", "steps", "min_clearance_m", "mean_clearance_m",
                        "rms_distance_error_m", "end"}) {
    d[k] = summary.at(k);
  }
  return d;
}

class BenchE2E : public CliTest {};

TEST_F(BenchE2E, RunsEqualDirectSimRunsWhateverTheJobsAndShards) {
  const std::string sweep = Write("sweep.yaml", kSweep);
  const CliResult full = Run("bench '" + sweep + "' --jobs 2 --out '" + Out("full") + "'");
  ASSERT_EQ(full.exit_code, 0) << full.err << full.out;
  EXPECT_THAT(full.out, HasSubstr("4 of 4 runs done (0 failed"));
  const auto results = ReadJsonl(dir_ / "full" / "results.jsonl");
  ASSERT_EQ(results.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(results[i]["index"].get<std::size_t>(), i);
  EXPECT_TRUE(fs::is_regular_file(dir_ / "full" / "report.md"));
  EXPECT_TRUE(fs::is_regular_file(dir_ / "full" / "plot.png"));

  // Run 3 (noise 0.3, seed 2) made directly: the independent reference.
  const CliResult direct = Run("sim --sensor ideal --world corridor --duration 5s --no-map "
                               "--flow-noise-rel 0.3 --seed 2 --no-progress --out '" +
                               Out("direct") + "'");
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  const Json direct_summary = Json::parse(Slurp(dir_ / "direct" / "summary.json"));
  EXPECT_EQ(results[3]["params"]["flow-noise-rel"], "0.3");
  EXPECT_EQ(results[3]["params"]["seed"], "2");
  EXPECT_EQ(Deterministic(results[3]["summary"]), Deterministic(direct_summary));
  // The noise matters (else the comparison above would prove little).
  EXPECT_NE(Deterministic(results[1]["summary"]), Deterministic(results[3]["summary"]));

  // Two shards, one job each, merged: the same results.
  for (int s = 0; s < 2; ++s) {
    const CliResult r = Run("bench '" + sweep + "' --jobs 1 --shard " + std::to_string(s) +
                            "/2 --out '" + Out("shard" + std::to_string(s)) + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("2 of 2 runs done"));
  }
  const CliResult merged = Run("bench '" + sweep + "' --merge '" + Out("shard0") + "' '" +
                               Out("shard1") + "' --out '" + Out("merged") + "'");
  ASSERT_EQ(merged.exit_code, 0) << merged.err;
  const auto merged_results = ReadJsonl(dir_ / "merged" / "results.jsonl");
  ASSERT_EQ(merged_results.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(merged_results[i]["params"], results[i]["params"]);
    EXPECT_EQ(Deterministic(merged_results[i]["summary"]), Deterministic(results[i]["summary"]));
  }

  // The same command again resumes: nothing is re-run (the logs are untouched).
  const auto log = dir_ / "full" / "logs" / "0002.log";
  const auto before = fs::last_write_time(log);
  const CliResult again = Run("bench '" + sweep + "' --jobs 2 --out '" + Out("full") + "'");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(fs::last_write_time(log), before);
  EXPECT_EQ(ReadJsonl(dir_ / "full" / "results.jsonl").size(), 4u);
}

TEST_F(BenchE2E, BadSweepsFailBeforeAnythingRuns) {
  ExpectFailure("bench '" + Write("a.yaml", "fixed:\n  sensor: ideal\n  colour: red\n") + "'",
                {"a.yaml:3", "'colour' is not an option of wallflow sim"});
  ExpectFailure("bench '" + Write("b.yaml", "vary:\n  seed: 4..1\n") + "'",
                {"b.yaml:2", "integer range"});
  ExpectFailure("bench '" + Out("missing.yaml") + "'", {"missing.yaml: no such sweep file"});
  ExpectFailure("bench --shard 3/3", {"--shard", "'3/3'"});
}

TEST_F(BenchE2E, AFailingRunIsReportedAndTheExitIsNonZero) {
  // One good run and one whose world does not exist.
  const std::string sweep = Write(
      "s.yaml", "fixed:\n  sensor: ideal\n  duration: 2s\n  no-map: true\n"
                "vary:\n  world: [corridor, no_such_world]\n");
  const CliResult r = Run("bench '" + sweep + "' --out '" + Out("o") + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("1 runs failed"));
  const auto results = ReadJsonl(dir_ / "o" / "results.jsonl");
  ASSERT_EQ(results.size(), 2u);
  EXPECT_TRUE(results[0].contains("summary"));
  EXPECT_THAT(results[1]["error"].get<std::string>(), HasSubstr("no_such_world"));
  EXPECT_THAT(Slurp(dir_ / "o" / "report.md"), HasSubstr("## Failed runs"));
}

}  // namespace
}  // namespace wallflow::testing
