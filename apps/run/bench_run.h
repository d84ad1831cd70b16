#pragma once
/// \file
/// `wallflow bench`: a sweep of `wallflow sim` runs over the cartesian product of
/// some options (worlds x flow methods x noise x missing-flow x seeds, or any
/// other option of `sim`), each run in its own child process, and a report of
/// the results grouped by everything but the seed.
///
/// A sweep is a YAML file:
///
///     fixed:                  # passed to every run (any option of `wallflow sim`)
///       sensor: ideal
///       duration: 10min
///     vary:                   # one run per combination; the last key varies fastest
///       world: [corner_room, gaps]
///       flow-noise-rel: [0, 0.1, 0.2]
///       seed: 1..5            # an integer range is a list
///       # world: gen:rooms:1001..1100   # so is PREFIX:A..B (generated worlds)
///     plot: flow-noise-rel    # optional: the x axis of the plots (a numeric vary key)
///
/// Runs are numbered in that order from 0; `--shard i/N` takes the runs whose
/// number is i modulo N, so N machines share a sweep and their results.jsonl
/// files merge (`--merge`). A run is a function of its options, so the results
/// do not depend on the number of jobs or shards.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace wallflow::loop {

/// One option setting of a sweep, with where it was written (for errors).
struct BenchSetting {
  std::string key;    ///< Long option name of `wallflow sim`, without dashes.
  std::string value;  ///< As passed on the command line (lists joined with ',').
  std::string where;  ///< "file:line".
};

/// One varied option and its values, in the order given.
struct BenchAxis {
  std::string key;
  std::vector<std::string> values;
  std::string where;
};

struct BenchSpec {
  std::string source;                 ///< File name, or "built-in robustness sweep".
  std::vector<BenchSetting> fixed;
  std::vector<BenchAxis> vary;
  std::string plot_axis;              ///< A vary key with numeric values, or empty.
};

/// Reads a sweep file. Throws std::runtime_error naming the file and line for
/// malformed YAML, unknown top-level keys, an empty or non-scalar list, a bad
/// integer range, a key given twice, or a plot axis that is not a numeric vary key.
/// Does not check that the keys are options of `sim` (see CheckBenchKeys).
BenchSpec ReadBenchSpec(const std::filesystem::path& file);

/// Parses the text of a sweep (`source` names it in errors).
BenchSpec ParseBenchSpec(const std::string& text, const std::string& source);

/// The built-in sweep (`wallflow bench` with no file): the 2D controller on the
/// ideal sensor in corner_room and gaps, relative flow noise 0 to 0.4 of the
/// mean |flow|, missing-flow handling on and off, 5 seeds, 10 simulated minutes.
BenchSpec DefaultBenchSpec();

/// Throws std::invalid_argument naming the file:line of the first key that
/// `is_option` rejects or that the sweep sets itself (out, config, no-progress).
void CheckBenchKeys(const BenchSpec& spec, const std::function<bool(const std::string&)>& is_option);

/// One run: its number and the values of the varied options (in vary order).
struct BenchRun {
  std::size_t index = 0;
  std::vector<std::pair<std::string, std::string>> params;
};

/// The cartesian product of the vary axes, last axis fastest, numbered from 0.
std::vector<BenchRun> ExpandBenchRuns(const BenchSpec& spec);

/// "i/N" with 0 <= i < N. Throws std::invalid_argument naming the text.
struct BenchShard {
  std::size_t index = 0, count = 1;
};
BenchShard ParseBenchShard(const std::string& text);
/// The runs of one shard: those whose index is shard.index modulo shard.count.
std::vector<BenchRun> SelectBenchShard(const std::vector<BenchRun>& runs, const BenchShard& shard);

/// The arguments after `wallflow` for one run: `sim`, the fixed settings, the
/// run's parameters (as key=value, later ones win), then --out run_dir and
/// --no-progress.
std::vector<std::string> BenchRunArguments(const BenchSpec& spec, const BenchRun& run,
                                           const std::filesystem::path& run_dir);

/// One line of results.jsonl: {"index", "params": {key: value}, "exit_code",
/// "summary": summary.json of the run | "error": the run's last stderr line}.
using BenchResult = nlohmann::ordered_json;

/// The report: one row per group of runs that differ only in their seed, with
/// the run count, failures, runs with a collision, total collisions, the lowest
/// min clearance and the medians of mean clearance, RMS distance error and
/// steps/s, as a Markdown document.
std::string BenchReportMarkdown(const BenchSpec& spec, const std::vector<BenchResult>& results,
                                const std::string& title);

/// Mean collisions per run and the lowest min clearance against the plot axis,
/// one curve per group of the other non-seed keys. Empty Mat if the spec has no
/// plot axis.
cv::Mat DrawBenchPlot(const BenchSpec& spec, const std::vector<BenchResult>& results);

struct BenchOptions {
  std::filesystem::path exe;       ///< The `wallflow` binary to run.
  std::filesystem::path out_dir;   ///< results.jsonl, report.md, plot.png, runs/, logs/.
  std::size_t jobs = 1;            ///< Runs at once (child processes), >= 1.
  BenchShard shard;
  bool progress = false;
  std::function<bool()> should_stop;  ///< Polled; true: start no more runs, interrupt the rest.
};

/// Runs the sweep's runs of `options.shard` (skipping runs already complete in
/// out_dir with the same arguments, so a stopped sweep resumes), then writes
/// results.jsonl (sorted by run index), report.md and plot.png atomically.
/// Returns the results. Throws std::runtime_error if out_dir cannot be written.
std::vector<BenchResult> RunBench(const BenchSpec& spec, const BenchOptions& options);

/// Reads results.jsonl files (e.g. of several shards), merged and sorted by run
/// index; throws std::runtime_error naming the file and line of a bad line or a
/// run index found twice.
std::vector<BenchResult> ReadBenchResults(const std::vector<std::filesystem::path>& files);

/// Writes results.jsonl, report.md and plot.png into `dir` (atomically each).
void WriteBenchReport(const BenchSpec& spec, const std::vector<BenchResult>& results,
                      const std::filesystem::path& dir, const std::string& title);

}  // namespace wallflow::loop
