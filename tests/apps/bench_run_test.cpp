// The sweep library of `wallflow bench`: sweep files, the run product, shards,
// and the report's aggregates against values worked out by hand from synthetic
// results.
#include "apps/run/bench_run.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>

namespace wallflow::loop {
namespace {

using ::testing::HasSubstr;

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(BenchSpec, ProductIsInVaryOrderWithTheLastAxisFastest) {
  const auto spec = ParseBenchSpec(
      "fixed:\n  sensor: ideal\n  start: [1, 2, 90deg]\n"
      "vary:\n  world: [a, b]\n  flow-noise-rel: [0, 0.5, 1]\n  seed: 3..4\n",
      "s.yaml");
  ASSERT_EQ(spec.fixed.size(), 2u);
  EXPECT_EQ(spec.fixed[1].value, "1,2,90deg");  // a list option is joined as on the command line
  EXPECT_EQ(spec.fixed[1].where, "s.yaml:3");
  const auto runs = ExpandBenchRuns(spec);
  ASSERT_EQ(runs.size(), 2u * 3u * 2u);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(runs[i].index, i);
    // Mixed radix with digits (world, noise, seed), seed least significant.
    const std::size_t world = i / 6, noise = (i / 2) % 3, seed = i % 2;
    EXPECT_EQ(runs[i].params[0].second, std::string(1, static_cast<char>('a' + world)));
    EXPECT_EQ(runs[i].params[1].second, (std::vector<std::string>{"0", "0.5", "1"})[noise]);
    EXPECT_EQ(runs[i].params[2].second, std::to_string(3 + seed));
  }
}

TEST(BenchSpec, NoVaryIsOneRun) {
  const auto runs = ExpandBenchRuns(ParseBenchSpec("fixed:\n  duration: 5s\n", "s"));
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_TRUE(runs[0].params.empty());
}

TEST(BenchSpec, PrefixedRangesListGeneratedWorlds) {
  const auto spec = ParseBenchSpec(
      "vary:\n  world: [gen:rooms:1001..1003, gen:halls:7..7, corner_room]\n", "s");
  ASSERT_EQ(spec.vary.size(), 1u);
  const std::vector<std::string> expected = {"gen:rooms:1001", "gen:rooms:1002", "gen:rooms:1003",
                                             "gen:halls:7", "corner_room"};
  EXPECT_EQ(spec.vary[0].values, expected);
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  world: gen:rooms:9..2\n", "s.yaml"); }),
              HasSubstr("s.yaml:2: 'world': expected an integer range A..B or PREFIX:A..B"));
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  world: gen:rooms:a..2\n", "s.yaml"); }),
              HasSubstr("got 'gen:rooms:a..2'"));
}

TEST(BenchSpec, ErrorsNameTheFileAndLine) {
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  seed: [1, 2\n", "s.yaml"); }),
              HasSubstr("s.yaml:"));
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("fixed: {}\nvarry:\n  seed: 1\n", "s.yaml"); }),
              HasSubstr("s.yaml:2: unknown key 'varry'"));
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  seed: 5..2\n", "s.yaml"); }),
              HasSubstr("s.yaml:2: 'seed': expected an integer range"));
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  world: []\n", "s.yaml"); }),
              HasSubstr("s.yaml:2: 'world' has no values"));
  EXPECT_THAT(
      MessageOf([] { ParseBenchSpec("fixed:\n  seed: 1\nvary:\n  seed: [1, 2]\n", "s.yaml"); }),
      HasSubstr("s.yaml:4: 'seed' is set twice"));
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  world: [a, b]\nplot: world\n", "s.yaml"); }),
              HasSubstr("must be numbers (got 'a')"));
  EXPECT_THAT(MessageOf([] { ParseBenchSpec("vary:\n  seed: [1]\nplot: speed\n", "s.yaml"); }),
              HasSubstr("'speed' is not a vary key"));
  EXPECT_THAT(MessageOf([] { ReadBenchSpec("/nonexistent/sweep.yaml"); }),
              HasSubstr("/nonexistent/sweep.yaml: no such sweep file"));
}

TEST(BenchSpec, UnderscoresReadAsDashes) {
  const auto spec = ParseBenchSpec("vary:\n  flow_noise_rel: [0, 1]\nplot: flow_noise_rel\n", "s");
  EXPECT_EQ(spec.vary[0].key, "flow-noise-rel");
  EXPECT_EQ(spec.plot_axis, "flow-noise-rel");
}

TEST(BenchSpec, KeysAreCheckedAgainstTheOptions) {
  const auto spec = ParseBenchSpec("fixed:\n  speed: 1\nvary:\n  colour: [red]\n", "s.yaml");
  const auto known = [](const std::string& k) { return k == "speed" || k == "out"; };
  EXPECT_THAT(MessageOf([&] { CheckBenchKeys(spec, known); }),
              HasSubstr("s.yaml:4: 'colour' is not an option of wallflow sim"));
  const auto own = ParseBenchSpec("fixed:\n  out: x\n", "s.yaml");
  EXPECT_THAT(MessageOf([&] { CheckBenchKeys(own, known); }),
              HasSubstr("s.yaml:2: 'out' is set by the sweep itself"));
}

TEST(BenchSpec, TheDefaultSweepIsWellFormed) {
  const auto spec = DefaultBenchSpec();
  EXPECT_EQ(ExpandBenchRuns(spec).size(), 2u * 2u * 4u * 5u);
  EXPECT_EQ(spec.plot_axis, "flow-noise-rel");
}

TEST(BenchShard, ShardsPartitionTheRuns) {
  const auto runs = ExpandBenchRuns(ParseBenchSpec("vary:\n  seed: 1..23\n", "s"));
  for (std::size_t n : {1u, 2u, 3u, 7u, 30u}) {
    std::set<std::size_t> seen;
    std::size_t smallest = runs.size(), largest = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto part = SelectBenchShard(runs, ParseBenchShard(std::to_string(i) + "/" + std::to_string(n)));
      smallest = std::min(smallest, part.size());
      largest = std::max(largest, part.size());
      for (const auto& r : part) EXPECT_TRUE(seen.insert(r.index).second) << "run in two shards";
    }
    EXPECT_EQ(seen.size(), runs.size()) << n << " shards";
    EXPECT_LE(largest - smallest, 1u) << n << " shards";
  }
  for (const char* bad : {"2/2", "-1/3", "1", "a/b", "0/0", "1/2/3"}) {
    EXPECT_THAT(MessageOf([bad] { ParseBenchShard(bad); }), HasSubstr(std::string("'") + bad + "'"));
  }
}

TEST(BenchRunArguments, FixedThenParamsThenOutput) {
  const auto spec = ParseBenchSpec("fixed:\n  sensor: ideal\nvary:\n  seed: [7]\n", "s");
  const auto args = BenchRunArguments(spec, ExpandBenchRuns(spec)[0], "/tmp/o/0000");
  EXPECT_EQ(args, (std::vector<std::string>{"sim", "sensor=ideal", "seed=7", "--out", "/tmp/o/0000",
                                            "--no-progress"}));
}

BenchResult Result(std::size_t index, const std::string& world, const std::string& noise,
                   const std::string& seed, int collisions, double min_c, double mean_c) {
  BenchResult r;
  r["index"] = index;
  r["params"] = {{"world", world}, {"flow-noise-rel", noise}, {"seed", seed}};
  r["exit_code"] = 0;
  r["summary"] = {{"collisions", collisions},  {"min_clearance_m", min_c},
                  {"mean_clearance_m", mean_c}, {"rms_distance_error_m", 0.1},
                  {"steps_per_s", 1000.0},      {"interrupted", false}};
  return r;
}

TEST(BenchReport, RowsAggregateOverSeeds) {
  const auto spec = ParseBenchSpec(
      "vary:\n  world: [a, b]\n  flow-noise-rel: [0, 0.2]\n  seed: 1..3\nplot: flow-noise-rel\n",
      "s.yaml");
  std::vector<BenchResult> results = {
      Result(0, "a", "0", "1", 0, 0.50, 1.0), Result(1, "a", "0", "2", 2, 0.10, 2.0),
      Result(2, "a", "0", "3", 1, 0.30, 4.0), Result(3, "a", "0.2", "1", 0, 0.40, 1.5),
  };
  BenchResult failed;
  failed["index"] = 4;
  failed["params"] = {{"world", "a"}, {"flow-noise-rel", "0.2"}, {"seed", "2"}};
  failed["exit_code"] = 1;
  failed["error"] = "wallflow: error: boom";
  results.push_back(failed);
  const std::string md = BenchReportMarkdown(spec, results, "T");
  // Group (a, 0): 3 runs, 0 failed, 2 with a collision, 3 collisions, lowest 0.100,
  // median mean clearance of {1, 2, 4} = 2.000.
  EXPECT_THAT(md, HasSubstr("| a | 0 | 3 | 0 | 2 | 3 | 0.100 | 2.000 | 0.100 | 1000 |"));
  // Group (a, 0.2): 2 runs, 1 failed, the other collision-free at 0.400.
  EXPECT_THAT(md, HasSubstr("| a | 0.2 | 2 | 1 | 0 | 0 | 0.400 | 1.500 | 0.100 | 1000 |"));
  EXPECT_THAT(md, HasSubstr("5 runs (1 failed, 0 interrupted)"));
  EXPECT_THAT(md, HasSubstr("run 4"));
  EXPECT_THAT(md, HasSubstr("boom"));
  const cv::Mat plot = DrawBenchPlot(spec, results);
  EXPECT_FALSE(plot.empty());
  EXPECT_EQ(plot.type(), CV_8UC3);
}

TEST(BenchResults, MergeSortsByIndexAndRejectsDuplicates) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("bench_merge_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const auto a = Result(2, "a", "0", "1", 0, 1, 1), b = Result(0, "a", "0", "2", 0, 1, 1),
             c = Result(1, "a", "0", "3", 0, 1, 1);
  std::ofstream(dir / "s0.jsonl") << a.dump() << "\n" << b.dump() << "\n";
  std::ofstream(dir / "s1.jsonl") << c.dump() << "\n";
  const auto merged = ReadBenchResults({dir / "s0.jsonl", dir / "s1.jsonl"});
  ASSERT_EQ(merged.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(merged[i]["index"].get<std::size_t>(), i);
  std::ofstream(dir / "dup.jsonl") << c.dump() << "\n";
  EXPECT_THAT(MessageOf([&] { ReadBenchResults({dir / "s1.jsonl", dir / "dup.jsonl"}); }),
              HasSubstr("dup.jsonl:1: run 1 appears twice"));
  std::ofstream(dir / "bad.jsonl") << a.dump() << "\n{oops\n";
  EXPECT_THAT(MessageOf([&] { ReadBenchResults({dir / "bad.jsonl"}); }), HasSubstr("bad.jsonl:2"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wallflow::loop
