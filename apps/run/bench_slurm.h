#pragma once
/// \file
/// `wallflow bench --slurm`: a sweep as a Slurm job array, one array task per
/// shard (`wallflow bench SWEEP --shard $SLURM_ARRAY_TASK_ID/N` into
/// OUT/shards/<task>/), and a merge job that runs after every task succeeded
/// (`--dependency=afterok`) and writes results.jsonl, report.md and plot.png
/// into OUT. The runs are the same as a local `wallflow bench` (a run is a
/// function of its options), so the merged results equal the local ones but for
/// the wall-clock fields.
///
/// Files, all under OUT/slurm/: shards.sbatch (the array), merge.sbatch,
/// submit.sh (submits both and prints "ARRAY_ID MERGE_ID"), and the jobs' logs
/// shard-<task>.log and merge.log.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace wallflow::loop {

struct SlurmBenchOptions {
  std::filesystem::path exe;      ///< The wallflow binary the jobs run (absolute).
  std::filesystem::path sweep;    ///< The sweep file (absolute); empty: the built-in sweep.
  std::filesystem::path out_dir;  ///< OUT (absolute); the merged report goes here.
  std::size_t shards = 1;         ///< Array tasks, >= 1 (at most the number of runs).
  std::size_t cpus_per_task = 1;  ///< --cpus-per-task, and each shard's --jobs.
  std::string partition;          ///< --partition; empty: the cluster's default.
  std::string time;               ///< --time of each job (Slurm's syntax); empty: the default.
  std::vector<std::string> sbatch_args;  ///< More #SBATCH lines, e.g. --account=proj.
};

struct SlurmScripts {
  std::filesystem::path shards, merge, submit;
};

/// POSIX shell single quoting: the text as one word, whatever it holds.
std::string ShellQuote(const std::string& text);

/// The job array's script (see the file comment).
std::string SlurmShardScript(const SlurmBenchOptions& options);
/// The merge job's script; its dependency is given at submission (submit.sh).
std::string SlurmMergeScript(const SlurmBenchOptions& options);

/// Writes the three scripts into OUT/slurm/ (creating it). Throws
/// std::invalid_argument for shards or cpus_per_task of 0, a relative path, or
/// an option holding a newline; std::runtime_error if a file cannot be written.
SlurmScripts WriteSlurmScripts(const SlurmBenchOptions& options);

struct SlurmJobs {
  std::string array_id, merge_id;
};

/// Runs submit.sh; throws std::runtime_error with sbatch's last message if it fails.
SlurmJobs SubmitSlurmScripts(const SlurmScripts& scripts);

/// Whether `program` is an executable file in a folder of PATH.
bool OnPath(const std::string& program);

/// Polls `scontrol show job` every poll_s seconds until the job has ended.
/// Returns if it COMPLETED; throws std::runtime_error naming its final state
/// (FAILED, CANCELLED: e.g. a shard failed, so afterok was never satisfied,
/// TIMEOUT, ...) and `logs`. `should_stop` returning true abandons the wait
/// (the jobs keep running) with std::runtime_error.
void WaitForSlurmJob(const std::string& job_id, const std::string& logs, double poll_s,
                     const std::function<bool()>& should_stop);

}  // namespace wallflow::loop
