// `wallflow bench`: a sweep of sim runs (worlds x methods x noise x gaps x seeds)
// in child processes, with results.jsonl, report.md and plot.png.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "apps/cli/commands.h"
#include "apps/run/bench_run.h"
#include "apps/run/bench_slurm.h"
#include "apps/io/outputs.h"
#include "apps/io/progress.h"

namespace wallflow::apps {
namespace {

struct BenchArgs {
  std::string sweep, out, shard = "0/1";
  std::size_t jobs = 0;
  std::vector<std::string> merge;
  bool no_progress = false, list = false;
  // Slurm: the sweep as a job array and a merge job (apps/run/bench_slurm.h).
  bool slurm = false, slurm_dry_run = false, wait = false;
  std::size_t slurm_shards = 0, cpus_per_task = 1;
  std::string partition, time;
  std::vector<std::string> sbatch_args;
};

/// The running binary (children are started from it, so a sweep never mixes versions).
std::filesystem::path SelfExe() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("bench: cannot find the wallflow binary (/proc/self/exe)");
  return p;
}

/// --slurm / --slurm-dry-run: writes the scripts, submits them, and with --wait
/// blocks until the merge job is done.
void RunSlurm(const BenchArgs& a, const loop::BenchSpec& spec, std::size_t run_count) {
  if (!a.merge.empty() || a.shard != "0/1") {
    throw std::invalid_argument("--slurm: shards and the merge are the jobs' own: drop --shard and --merge");
  }
  if (a.wait && a.slurm_dry_run) throw std::invalid_argument("--wait: nothing is submitted with --slurm-dry-run");
  if (!a.slurm_dry_run && !loop::OnPath("sbatch")) {
    throw std::runtime_error("--slurm: sbatch not found on PATH (no Slurm here? ./run slurm-up starts one)");
  }
  loop::SlurmBenchOptions o;
  o.exe = SelfExe();
  if (!a.sweep.empty()) o.sweep = std::filesystem::absolute(a.sweep);
  o.out_dir = std::filesystem::absolute(a.out.empty() ? loop::DefaultOutDir("bench") : std::filesystem::path(a.out));
  o.shards = a.slurm_shards > 0 ? a.slurm_shards : std::min<std::size_t>(run_count, 1000);
  if (o.shards > run_count) {
    throw std::invalid_argument("--slurm-shards: " + std::to_string(o.shards) + " shards for " +
                                std::to_string(run_count) + " runs (at most one shard per run)");
  }
  o.cpus_per_task = a.cpus_per_task;
  o.partition = a.partition;
  o.time = a.time;
  o.sbatch_args = a.sbatch_args;
  const loop::SlurmScripts scripts = loop::WriteSlurmScripts(o);
  if (a.slurm_dry_run) {
    std::printf("wrote %s, %s and %s (%zu shards of %zu runs); submit with: sh %s\n",
                scripts.shards.string().c_str(), scripts.merge.string().c_str(),
                scripts.submit.string().c_str(), o.shards, run_count, scripts.submit.string().c_str());
    return;
  }
  const loop::SlurmJobs jobs = loop::SubmitSlurmScripts(scripts);
  std::printf("submitted job array %s (%zu shards of %zu runs) and merge job %s (afterok); logs in %s\n",
              jobs.array_id.c_str(), o.shards, run_count, jobs.merge_id.c_str(),
              (o.out_dir / "slurm").string().c_str());
  if (!a.wait) {
    std::printf("the merged report will be %s (squeue to follow the jobs)\n",
                (o.out_dir / "report.md").string().c_str());
    return;
  }
  std::fflush(stdout);
  loop::InstallSigintHandler();
  loop::WaitForSlurmJob(jobs.merge_id, (o.out_dir / "slurm").string() + "/*.log", 2.0,
                        [] { return loop::SigintRequested(); });
  std::printf("merged: %s (results.jsonl, report.md%s)\n", (o.out_dir / "report.md").string().c_str(),
              spec.plot_axis.empty() ? "" : ", plot.png");
}

void Run(const BenchArgs& a) {
  loop::BenchSpec spec = a.sweep.empty() ? loop::DefaultBenchSpec() : loop::ReadBenchSpec(a.sweep);
  {
    // Every key must be an option of `wallflow sim`: checked before anything runs.
    CLI::App probe;
    AddSimCommand(probe);
    const CLI::App* sim = probe.get_subcommand("sim");
    loop::CheckBenchKeys(spec, [sim](const std::string& key) {
      return key != "help" && sim->get_option_no_throw("--" + key) != nullptr;
    });
  }
  const auto shard = loop::ParseBenchShard(a.shard);
  const auto all_runs = loop::ExpandBenchRuns(spec);
  const auto runs = loop::SelectBenchShard(all_runs, shard);
  if (a.slurm || a.slurm_dry_run) {
    RunSlurm(a, spec, all_runs.size());
    return;
  }
  if (a.wait) throw std::invalid_argument("--wait: only with --slurm");

  if (a.list) {
    for (const auto& run : runs) {
      std::string line = std::to_string(run.index) + ":";
      for (const auto& arg : loop::BenchRunArguments(spec, run, "OUT/runs/" + std::to_string(run.index))) {
        line += " " + arg;
      }
      std::printf("%s\n", line.c_str());
    }
    return;
  }

  const std::filesystem::path out =
      a.out.empty() ? loop::DefaultOutDir("bench") : std::filesystem::path(a.out);
  if (!a.merge.empty()) {
    std::vector<std::filesystem::path> files;
    for (const auto& m : a.merge) {
      files.push_back(std::filesystem::is_directory(m) ? std::filesystem::path(m) / "results.jsonl"
                                                       : std::filesystem::path(m));
    }
    const auto results = loop::ReadBenchResults(files);
    std::filesystem::create_directories(out);
    loop::WriteBenchReport(spec, results, out, "wallflow bench (merged)");
    std::printf("merged %zu results of %zu runs into %s: results.jsonl, report.md%s\n",
                results.size(), all_runs.size(), out.string().c_str(),
                spec.plot_axis.empty() ? "" : ", plot.png");
    return;
  }

  loop::BenchOptions o;
  o.exe = SelfExe();
  o.out_dir = out;
  o.jobs = a.jobs > 0 ? a.jobs : std::max(1u, std::thread::hardware_concurrency());
  o.shard = shard;
  o.progress = !a.no_progress && loop::ProgressBar::StderrIsTerminal();
  loop::InstallSigintHandler();
  o.should_stop = [] { return loop::SigintRequested(); };
  const auto results = loop::RunBench(spec, o);

  std::size_t failed = 0, with_collision = 0;
  for (const auto& r : results) {
    if (!r.contains("summary")) ++failed;
    else if (r["summary"].value("collisions", 0) > 0) ++with_collision;
  }
  std::printf("%zu of %zu runs done (%zu failed, %zu with a collision)%s\n", results.size(),
              runs.size(), failed, with_collision,
              loop::SigintRequested() ? ", interrupted: run the same command again to resume" : "");
  std::printf("outputs in %s: results.jsonl, report.md%s, runs/, logs/\n", out.string().c_str(),
              spec.plot_axis.empty() ? "" : ", plot.png");
  if (failed > 0) throw std::runtime_error(std::to_string(failed) + " runs failed: see report.md");
}

}  // namespace

void AddBenchCommand(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  CLI::App* sub = AddCommand(app, "bench", R"(
Run a sweep of `wallflow sim` runs: every combination of the values listed under
'vary' in a YAML sweep file, with the settings under 'fixed', each in its own process
(--jobs at once), and report collisions and clearance grouped by all but the seed.
With no file: the built-in robustness sweep (ideal sensor, corner_room and gaps,
missing-flow on/off, relative flow noise 0-0.4, 5 seeds, 10 min each).
Sweep file:
  fixed: {sensor: ideal, duration: 10min}
  vary: {world: [corner_room, gaps], flow-noise-rel: [0, 0.2], seed: 1..5}
  plot: flow-noise-rel
Writes results.jsonl (one JSON line per run), report.md, plot.png, runs/NNNN/ (each
run's outputs) and logs/ into --out. Ctrl-C stops cleanly; the same command resumes,
skipping runs already complete. --shard i/N runs every N-th run (for N machines);
--merge DIR... combines their results. --slurm submits the sweep to Slurm as a job
array (one task per shard, into OUT/shards/K) and a merge job after it (afterok) that
writes the report into --out; --slurm-dry-run only writes the scripts (OUT/slurm/).
Example: wallflow bench data/configs/bench_rendered.yaml --jobs 2 --out runs/b1
)", nullptr, /*last_wins=*/false);
  sub->add_option("sweep", a->sweep, "Sweep file (YAML); default: the built-in robustness sweep");
  sub->add_option("--out", a->out, "Output folder (default: a fresh folder under runs/)");
  sub->add_option("--jobs", a->jobs, "Runs at once (default: the number of cores)");
  sub->add_option("--shard", a->shard, "i/N: only the runs whose number is i modulo N")
      ->capture_default_str();
  sub->add_option("--merge", a->merge,
                  "Merge the results.jsonl of these folders (shards) into --out instead of running")
      ->expected(1, -1);
  sub->add_flag("--slurm", a->slurm,
                "Submit the sweep to Slurm: a job array of shards and a merge job (sbatch)");
  sub->add_flag("--slurm-dry-run", a->slurm_dry_run,
                "Write the Slurm scripts (OUT/slurm/shards.sbatch, merge.sbatch, submit.sh) only");
  sub->add_flag("--wait", a->wait, "With --slurm: wait for the merge job, then say where the report is");
  sub->add_option("--slurm-shards", a->slurm_shards,
                  "With --slurm: array tasks (default: one per run, at most 1000)");
  sub->add_option("--partition", a->partition, "With --slurm: sbatch --partition");
  sub->add_option("--time", a->time, "With --slurm: sbatch --time of each job (e.g. 2:00:00)");
  sub->add_option("--cpus-per-task", a->cpus_per_task,
                  "With --slurm: sbatch --cpus-per-task, and the runs at once in each shard")
      ->capture_default_str();
  sub->add_option("--sbatch-arg", a->sbatch_args,
                  "With --slurm: one more #SBATCH option for both jobs (repeatable), e.g. "
                  "--sbatch-arg=--account=proj");
  sub->add_flag("--list", a->list, "Print the runs (number and sim arguments) and exit");
  sub->add_flag("--no-progress", a->no_progress, "No progress bar even on a terminal");
  sub->callback([a] { Run(*a); });
}

}  // namespace wallflow::apps
