#include "apps/run/bench_slurm.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fmt/format.h>
#include <stdexcept>
#include <thread>

#include "apps/io/outputs.h"

namespace wallflow::loop {
namespace {

namespace fs = std::filesystem;

void RequireAbsolute(const fs::path& p, const char* what) {
  if (!p.empty() && !p.is_absolute()) {
    throw std::invalid_argument(fmt::format("bench --slurm: {} must be absolute, got '{}'", what, p.string()));
  }
}

void RequireOneLine(const std::string& text, const char* option) {
  if (text.find_first_of("\n\r") != std::string::npos) {
    throw std::invalid_argument(fmt::format("{}: must be one line, got '{}'", option, text));
  }
}

void Validate(const SlurmBenchOptions& o) {
  if (o.shards < 1) throw std::invalid_argument("--slurm-shards: expected at least 1");
  if (o.cpus_per_task < 1) throw std::invalid_argument("--cpus-per-task: expected at least 1");
  RequireAbsolute(o.exe, "the wallflow binary");
  RequireAbsolute(o.sweep, "the sweep file");
  RequireAbsolute(o.out_dir, "--out");
  // sbatch reads its #SBATCH lines itself, without a shell's quoting.
  if (o.out_dir.string().find_first_of(" \t\n\r") != std::string::npos) {
    throw std::invalid_argument(fmt::format(
        "--out: a folder for Slurm's logs cannot contain whitespace, got '{}'", o.out_dir.string()));
  }
  RequireOneLine(o.partition, "--partition");
  RequireOneLine(o.time, "--time");
  for (const auto& a : o.sbatch_args) RequireOneLine(a, "--sbatch-arg");
}

/// The #SBATCH lines both jobs share.
std::string CommonDirectives(const SlurmBenchOptions& o) {
  std::string s;
  if (!o.partition.empty()) s += "#SBATCH --partition=" + o.partition + "\n";
  if (!o.time.empty()) s += "#SBATCH --time=" + o.time + "\n";
  for (const auto& a : o.sbatch_args) s += "#SBATCH " + a + "\n";
  return s;
}

std::string BenchCommand(const SlurmBenchOptions& o) {
  return fmt::format("exec {} bench{}{}", ShellQuote(o.exe.string()), o.sweep.empty() ? "" : " ",
                     o.sweep.empty() ? std::string() : ShellQuote(o.sweep.string()));
}

/// Runs a shell command; returns its exit code and what it printed (stdout and stderr).
int RunCapture(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error(fmt::format("cannot run '{}'", command));
  char buf[4096];
  output->clear();
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) output->append(buf, n);
  const int status = ::pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::string ShellQuote(const std::string& text) {
  std::string q(1, '\'');
  for (char c : text) {
    if (c == '\'') {
      q.append("'\\''");
    } else {
      q.push_back(c);
    }
  }
  q.push_back('\'');
  return q;
}

std::string SlurmShardScript(const SlurmBenchOptions& o) {
  const std::string out = o.out_dir.string();
  return fmt::format(
      "#!/bin/bash\n"
      "# wallflow bench as a Slurm job array: task K runs shard K/{n} of the sweep\n"
      "# into {out}/shards/K (written by wallflow bench --slurm; submit.sh submits it).\n"
      "#SBATCH --job-name=wallflow-bench\n"
      "#SBATCH --array=0-{last}\n"
      "#SBATCH --ntasks=1\n"
      "#SBATCH --cpus-per-task={cpus}\n"
      "#SBATCH --output={out}/slurm/shard-%a.log\n"
      "{common}"
      "set -euo pipefail\n"
      "{cmd} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --jobs {cpus} \\\n"
      "  --out {qout}/shards/\"${{SLURM_ARRAY_TASK_ID}}\" --no-progress\n",
      fmt::arg("n", o.shards), fmt::arg("last", o.shards - 1), fmt::arg("cpus", o.cpus_per_task),
      fmt::arg("out", out), fmt::arg("qout", ShellQuote(out)), fmt::arg("common", CommonDirectives(o)),
      fmt::arg("cmd", BenchCommand(o)));
}

std::string SlurmMergeScript(const SlurmBenchOptions& o) {
  const std::string out = o.out_dir.string();
  std::string shards;
  for (std::size_t k = 0; k < o.shards; ++k) {
    shards += " \\\n  " + ShellQuote((o.out_dir / "shards" / std::to_string(k)).string());
  }
  return fmt::format(
      "#!/bin/bash\n"
      "# Merges the {n} shards of the job array into {out}: results.jsonl, report.md\n"
      "# (submitted by submit.sh with --dependency=afterok on the array).\n"
      "#SBATCH --job-name=wallflow-bench-merge\n"
      "#SBATCH --ntasks=1\n"
      "#SBATCH --cpus-per-task=1\n"
      "#SBATCH --output={out}/slurm/merge.log\n"
      "{common}"
      "set -euo pipefail\n"
      "{cmd} --out {qout} --merge{shards}\n",
      fmt::arg("n", o.shards), fmt::arg("out", out), fmt::arg("qout", ShellQuote(out)),
      fmt::arg("common", CommonDirectives(o)), fmt::arg("cmd", BenchCommand(o)),
      fmt::arg("shards", shards));
}

SlurmScripts WriteSlurmScripts(const SlurmBenchOptions& o) {
  Validate(o);
  const fs::path dir = o.out_dir / "slurm";
  fs::create_directories(dir);
  SlurmScripts s{dir / "shards.sbatch", dir / "merge.sbatch", dir / "submit.sh"};
  WriteFileAtomic(s.shards, SlurmShardScript(o));
  WriteFileAtomic(s.merge, SlurmMergeScript(o));
  // --parsable prints "ID" or "ID;CLUSTER"; --kill-on-invalid-dep cancels the
  // merge when a task fails (afterok can then never be satisfied).
  WriteFileAtomic(s.submit, fmt::format(
      "#!/bin/sh\n"
      "# Submits the job array, then the merge job after it; prints ARRAY_ID MERGE_ID.\n"
      "set -e\n"
      "array=$(sbatch --parsable {shards})\n"
      "array=${{array%%;*}}\n"
      "merge=$(sbatch --parsable --dependency=afterok:\"$array\" --kill-on-invalid-dep=yes {merge})\n"
      "echo \"$array ${{merge%%;*}}\"\n",
      fmt::arg("shards", ShellQuote(s.shards.string())), fmt::arg("merge", ShellQuote(s.merge.string()))));
  for (const auto& p : {s.shards, s.merge, s.submit}) ::chmod(p.c_str(), 0755);
  return s;
}

bool OnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return false;
  const std::string all = path;
  for (std::size_t begin = 0; begin <= all.size();) {
    const std::size_t end = std::min(all.find(':', begin), all.size());
    const fs::path candidate = fs::path(all.substr(begin, end - begin)) / program;
    if (end > begin && ::access(candidate.c_str(), X_OK) == 0) return true;
    begin = end + 1;
  }
  return false;
}

SlurmJobs SubmitSlurmScripts(const SlurmScripts& scripts) {
  std::string output;
  const int code = RunCapture("/bin/sh " + ShellQuote(scripts.submit.string()), &output);
  output = Trim(output);
  const auto nl = output.rfind('\n');
  const std::string last = nl == std::string::npos ? output : output.substr(nl + 1);
  const auto space = last.find(' ');
  if (code != 0 || space == std::string::npos) {
    throw std::runtime_error(fmt::format("bench --slurm: {} failed (exit {}): {}",
                                         scripts.submit.string(), code, last));
  }
  return {last.substr(0, space), last.substr(space + 1)};
}

void WaitForSlurmJob(const std::string& job_id, const std::string& logs, double poll_s,
                     const std::function<bool()>& should_stop) {
  const std::string command = "scontrol show job -o " + ShellQuote(job_id);
  for (;;) {
    std::string output;
    const int code = RunCapture(command, &output);
    const auto at = output.find("JobState=");
    if (code != 0 || at == std::string::npos) {
      throw std::runtime_error(fmt::format("bench --wait: {}: {}", command, Trim(output)));
    }
    const std::string state = output.substr(at + 9, output.find(' ', at) - at - 9);
    if (state == "COMPLETED") return;
    const bool waiting = state == "PENDING" || state == "RUNNING" || state == "CONFIGURING" ||
                         state == "COMPLETING" || state == "SUSPENDED" || state == "REQUEUED" ||
                         state == "RESIZING";
    if (!waiting) {
      throw std::runtime_error(
          fmt::format("bench --wait: Slurm job {} ended {}: see {}", job_id, state, logs));
    }
    for (double t = 0; t < poll_s; t += 0.1) {
      if (should_stop && should_stop()) {
        throw std::runtime_error(fmt::format(
            "bench --wait: interrupted; the jobs go on in Slurm (squeue; scancel {} and the "
            "array to stop them)", job_id));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
}

}  // namespace wallflow::loop
