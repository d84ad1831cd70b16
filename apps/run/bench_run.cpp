#include "apps/run/bench_run.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <yaml-cpp/yaml.h>

#include "apps/io/outputs.h"
#include "apps/io/plots.h"
#include "apps/io/progress.h"
#include "control/median.h"

extern char** environ;

namespace wallflow::loop {
namespace {

namespace fs = std::filesystem;

std::string Where(const std::string& source, const YAML::Node& node) {
  return fmt::format("{}:{}", source, node.Mark().line + 1);
}

std::string NormaliseKey(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

bool IsInteger(const std::string& s, long long* value) {
  if (s.empty()) return false;
  std::size_t used = 0;
  try {
    *value = std::stoll(s, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == s.size();
}

bool IsNumber(const std::string& s, double* value) {
  if (s.empty()) return false;
  std::size_t used = 0;
  try {
    *value = std::stod(s, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == s.size() && std::isfinite(*value);
}

/// "A..B" (integers, A <= B) as the list A, A+1, ..., B, and "P:A..B" (P up to
/// the last ':' before the dots, e.g. gen:rooms:1001..1100) as P:A, ..., P:B;
/// otherwise the value itself.
std::vector<std::string> ExpandRange(const std::string& text, const std::string& where,
                                     const std::string& key) {
  const auto dots = text.find("..");
  if (dots == std::string::npos) return {text};
  const auto colon = text.rfind(':', dots);
  const std::string prefix = colon == std::string::npos ? "" : text.substr(0, colon + 1);
  long long a = 0, b = 0;
  if (!IsInteger(text.substr(prefix.size(), dots - prefix.size()), &a) ||
      !IsInteger(text.substr(dots + 2), &b) || b < a || b - a > 100000) {
    throw std::runtime_error(fmt::format(
        "{}: '{}': expected an integer range A..B or PREFIX:A..B with A <= B, got '{}'", where,
        key, text));
  }
  std::vector<std::string> out;
  for (long long v = a; v <= b; ++v) out.push_back(prefix + std::to_string(v));
  return out;
}

std::string ScalarText(const std::string& source, const std::string& key, const YAML::Node& v) {
  if (v.IsScalar()) return v.as<std::string>();
  if (v.IsSequence()) {  // a list-valued option of sim, e.g. start: [1, 2, 90deg]
    std::string joined;
    for (const auto& item : v) {
      if (!item.IsScalar()) {
        throw std::runtime_error(
            fmt::format("{}: '{}' must be a scalar or a list of scalars", Where(source, item), key));
      }
      if (!joined.empty()) joined += ',';
      joined += item.as<std::string>();
    }
    return joined;
  }
  throw std::runtime_error(fmt::format("{}: '{}' has no value", Where(source, v), key));
}

/// Results grouped by every parameter but the seed, groups in first-seen order.
struct Group {
  std::vector<std::pair<std::string, std::string>> params;  // without seed
  std::vector<const BenchResult*> results;
};

std::vector<Group> GroupResults(const std::vector<BenchResult>& results,
                                const std::string& also_drop = "") {
  std::vector<Group> groups;
  std::map<std::string, std::size_t> by_key;
  for (const auto& r : results) {
    Group g;
    std::string key;
    for (const auto& [k, v] : r.at("params").items()) {
      if (k == "seed" || k == also_drop) continue;
      g.params.emplace_back(k, v.get<std::string>());
      key += k + "=" + v.get<std::string>() + ";";
    }
    auto [it, inserted] = by_key.emplace(key, groups.size());
    if (inserted) groups.push_back(std::move(g));
    groups[it->second].results.push_back(&r);
  }
  return groups;
}

using control::Median;

/// A summary's number, or NaN when the run failed or the key is absent.
double SummaryNumber(const BenchResult& r, const char* key) {
  if (!r.contains("summary")) return std::nan("");
  const auto& s = r.at("summary");
  if (!s.contains(key) || !s.at(key).is_number()) return std::nan("");
  return s.at(key).get<double>();
}

std::string Fixed(double v, int digits) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : std::string("n/a");
}

std::string JoinParams(const std::vector<std::pair<std::string, std::string>>& params) {
  std::string s;
  for (const auto& [k, v] : params) {
    if (!s.empty()) s += ", ";
    s += k;
    s += ' ';
    s += v;
  }
  return s.empty() ? std::string("all runs") : s;
}

std::string ReadText(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string LastLine(const std::string& text) {
  std::string t = text;
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  const auto nl = t.rfind('\n');
  return nl == std::string::npos ? t : t.substr(nl + 1);
}

std::string JoinArgs(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) s += a + "\n";
  return s;
}

/// A running child: its run and pid.
struct Child {
  pid_t pid;
  const BenchRun* run;
};

pid_t Spawn(const fs::path& exe, const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> argv_s;
  argv_s.push_back(exe.string());
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  // Its own process group: a Ctrl-C at the terminal reaches the bench only, which
  // passes one SIGINT on (a second one would kill the child instead of stopping it).
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    throw std::runtime_error(
        fmt::format("bench: cannot start {}: {}", exe.string(), std::strerror(rc)));
  }
  return pid;
}

BenchResult ResultOf(const BenchRun& run, int exit_code, const fs::path& run_dir,
                     const fs::path& log) {
  BenchResult r;
  r["index"] = run.index;
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const auto& [k, v] : run.params) params[k] = v;
  r["params"] = params;
  r["exit_code"] = exit_code;
  const fs::path summary = run_dir / "summary.json";
  if (exit_code == 0 && fs::is_regular_file(summary)) {
    try {
      r["summary"] = nlohmann::ordered_json::parse(ReadText(summary));
    } catch (const nlohmann::json::exception& e) {
      r["error"] = fmt::format("{}: unreadable summary: {}", summary.string(), e.what());
    }
  } else {
    r["error"] = LastLine(ReadText(log));
  }
  return r;
}

std::string RunDirName(std::size_t index) { return fmt::format("{:04d}", index); }

}  // namespace

BenchSpec ParseBenchSpec(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(
        fmt::format("{}:{}: malformed YAML: {}", source, e.mark.line + 1, e.msg));
  }
  if (!root.IsMap()) {
    throw std::runtime_error(fmt::format(
        "{}: a sweep is a mapping with 'fixed', 'vary' and optionally 'plot'", source));
  }
  BenchSpec spec;
  spec.source = source;
  std::set<std::string> seen;
  auto claim = [&](const std::string& key, const YAML::Node& where) {
    if (!seen.insert(key).second) {
      throw std::runtime_error(
          fmt::format("{}: '{}' is set twice (in fixed and vary, or twice)", Where(source, where), key));
    }
  };
  for (const auto& kv : root) {
    const std::string top = kv.first.as<std::string>();
    const YAML::Node& value = kv.second;
    if (top == "fixed" || top == "vary") {
      if (value.IsNull()) continue;
      if (!value.IsMap()) {
        throw std::runtime_error(
            fmt::format("{}: '{}' must be a mapping of option: value", Where(source, kv.first), top));
      }
      for (const auto& item : value) {
        const std::string key = NormaliseKey(item.first.as<std::string>());
        claim(key, item.first);
        const std::string where = Where(source, item.first);
        if (top == "fixed") {
          spec.fixed.push_back({key, ScalarText(source, key, item.second), where});
          continue;
        }
        BenchAxis axis{key, {}, where};
        if (item.second.IsSequence()) {
          for (const auto& v : item.second) {
            if (!v.IsScalar()) {
              throw std::runtime_error(fmt::format(
                  "{}: the values of '{}' must be scalars", Where(source, v), key));
            }
            const auto expanded = ExpandRange(v.as<std::string>(), Where(source, v), key);
            axis.values.insert(axis.values.end(), expanded.begin(), expanded.end());
          }
        } else if (item.second.IsScalar()) {
          axis.values = ExpandRange(item.second.as<std::string>(), where, key);
        }
        if (axis.values.empty()) {
          throw std::runtime_error(fmt::format("{}: '{}' has no values to vary", where, key));
        }
        spec.vary.push_back(std::move(axis));
      }
    } else if (top == "plot") {
      if (!value.IsScalar()) {
        throw std::runtime_error(
            fmt::format("{}: 'plot' must name one vary key", Where(source, kv.first)));
      }
      spec.plot_axis = NormaliseKey(value.as<std::string>());
    } else {
      throw std::runtime_error(fmt::format(
          "{}: unknown key '{}' (a sweep has fixed, vary and plot)", Where(source, kv.first), top));
    }
  }
  if (!spec.plot_axis.empty()) {
    const auto it = std::find_if(spec.vary.begin(), spec.vary.end(),
                                 [&](const BenchAxis& a) { return a.key == spec.plot_axis; });
    if (it == spec.vary.end()) {
      throw std::runtime_error(
          fmt::format("{}: plot: '{}' is not a vary key", source, spec.plot_axis));
    }
    for (const auto& v : it->values) {
      double x = 0;
      if (!IsNumber(v, &x)) {
        throw std::runtime_error(fmt::format(
            "{}: plot: the values of '{}' must be numbers (got '{}')", it->where, it->key, v));
      }
    }
  }
  return spec;
}

BenchSpec ReadBenchSpec(const fs::path& file) {
  if (!fs::is_regular_file(file)) {
    throw std::runtime_error(fmt::format("{}: no such sweep file", file.string()));
  }
  return ParseBenchSpec(ReadText(file), file.string());
}

BenchSpec DefaultBenchSpec() {
  return ParseBenchSpec(R"(
fixed:
  sensor: ideal
  duration: 10min
  log-every: 200
vary:
  world: [corner_room, gaps]
  missing-flow: [on, off]
  flow-noise-rel: [0, 0.1, 0.2, 0.4]
  seed: 1..5
plot: flow-noise-rel
)",
                        "built-in robustness sweep");
}

void CheckBenchKeys(const BenchSpec& spec, const std::function<bool(const std::string&)>& is_option) {
  auto check = [&](const std::string& key, const std::string& where) {
    if (key == "out" || key == "config" || key == "no-progress") {
      throw std::invalid_argument(
          fmt::format("{}: '{}' is set by the sweep itself and cannot be given", where, key));
    }
    if (!is_option(key)) {
      throw std::invalid_argument(fmt::format(
          "{}: '{}' is not an option of wallflow sim (see wallflow sim --help)", where, key));
    }
  };
  for (const auto& s : spec.fixed) check(s.key, s.where);
  for (const auto& a : spec.vary) check(a.key, a.where);
}

std::vector<BenchRun> ExpandBenchRuns(const BenchSpec& spec) {
  std::vector<BenchRun> runs;
  std::vector<std::size_t> digit(spec.vary.size(), 0);
  for (std::size_t index = 0;; ++index) {
    BenchRun run;
    run.index = index;
    for (std::size_t a = 0; a < spec.vary.size(); ++a) {
      run.params.emplace_back(spec.vary[a].key, spec.vary[a].values[digit[a]]);
    }
    runs.push_back(std::move(run));
    // Odometer increment, last axis fastest.
    std::size_t a = spec.vary.size();
    while (a > 0) {
      --a;
      if (++digit[a] < spec.vary[a].values.size()) break;
      digit[a] = 0;
      if (a == 0) return runs;
    }
    if (spec.vary.empty()) return runs;
  }
}

BenchShard ParseBenchShard(const std::string& text) {
  const auto slash = text.find('/');
  long long i = -1, n = 0;
  if (slash == std::string::npos || !IsInteger(text.substr(0, slash), &i) ||
      !IsInteger(text.substr(slash + 1), &n) || n < 1 || i < 0 || i >= n) {
    throw std::invalid_argument(
        fmt::format("--shard: expected i/N with 0 <= i < N (e.g. 0/4), got '{}'", text));
  }
  return {static_cast<std::size_t>(i), static_cast<std::size_t>(n)};
}

std::vector<BenchRun> SelectBenchShard(const std::vector<BenchRun>& runs, const BenchShard& shard) {
  std::vector<BenchRun> out;
  for (const auto& r : runs) {
    if (r.index % shard.count == shard.index) out.push_back(r);
  }
  return out;
}

std::vector<std::string> BenchRunArguments(const BenchSpec& spec, const BenchRun& run,
                                           const fs::path& run_dir) {
  std::vector<std::string> args{"sim"};
  for (const auto& s : spec.fixed) args.push_back(s.key + "=" + s.value);
  for (const auto& [k, v] : run.params) args.push_back(k + "=" + v);
  args.push_back("--out");
  args.push_back(run_dir.string());
  args.push_back("--no-progress");
  return args;
}

std::string BenchReportMarkdown(const BenchSpec& spec, const std::vector<BenchResult>& results,
                                const std::string& title) {
  std::string md = fmt::format("# {}\n\nSweep: {}. {} runs", title, spec.source, results.size());
  std::size_t failed = 0, interrupted = 0;
  for (const auto& r : results) {
    if (!r.contains("summary")) ++failed;
    else if (r.at("summary").value("interrupted", false)) ++interrupted;
  }
  md += fmt::format(" ({} failed, {} interrupted).\n\n", failed, interrupted);
  if (!spec.fixed.empty()) {
    md += "Fixed:";
    for (const auto& s : spec.fixed) md += fmt::format(" `{}={}`", s.key, s.value);
    md += "\n\n";
  }
  md += "Each row: the runs that differ only in their seed. Collisions are contact events "
        "(docs/closed-loop.md); clearance in metres; medians over the row's runs.\n\n";
  const auto groups = GroupResults(results);
  std::vector<std::string> keys;
  if (!groups.empty()) {
    for (const auto& [k, v] : groups.front().params) keys.push_back(k);
  }
  std::string header = "|", rule = "|";
  for (const auto& k : keys) {
    header += " " + k + " |";
    rule += "---|";
  }
  header += " runs | failed | runs with a collision | collisions | lowest min clearance | "
            "median mean clearance | median rms distance error | median steps/s |\n";
  rule += "---:|---:|---:|---:|---:|---:|---:|---:|\n";
  md += header + rule;
  for (const auto& g : groups) {
    std::size_t n_failed = 0, with_collision = 0;
    double collisions = 0, lowest = INFINITY;
    std::vector<double> mean_c, rms, sps;
    for (const auto* r : g.results) {
      if (!r->contains("summary")) {
        ++n_failed;
        continue;
      }
      const double c = SummaryNumber(*r, "collisions");
      if (c > 0) ++with_collision;
      if (std::isfinite(c)) collisions += c;
      const double m = SummaryNumber(*r, "min_clearance_m");
      if (std::isfinite(m)) lowest = std::min(lowest, m);
      for (auto [key, out] : {std::pair{"mean_clearance_m", &mean_c},
                              std::pair{"rms_distance_error_m", &rms},
                              std::pair{"steps_per_s", &sps}}) {
        const double v = SummaryNumber(*r, key);
        if (std::isfinite(v)) out->push_back(v);
      }
    }
    std::string row = "|";
    for (const auto& [k, v] : g.params) row += " " + v + " |";
    row += fmt::format(" {} | {} | {} | {:.0f} | {} | {} | {} | {} |\n", g.results.size(), n_failed,
                       with_collision, collisions, Fixed(lowest, 3), Fixed(Median(mean_c), 3),
                       Fixed(Median(rms), 3), Fixed(Median(sps), 0));
    md += row;
  }
  std::vector<std::string> errors;
  for (const auto& r : results) {
    if (r.contains("error")) {
      errors.push_back(fmt::format("- run {} ({}): exit {}: {}", r.at("index").get<std::size_t>(),
                                   r.at("params").dump(), r.at("exit_code").get<int>(),
                                   r.at("error").get<std::string>()));
    }
  }
  if (!errors.empty()) {
    md += "\n## Failed runs\n\n";
    for (const auto& e : errors) md += e + "\n";
  }
  return md;
}

cv::Mat DrawBenchPlot(const BenchSpec& spec, const std::vector<BenchResult>& results) {
  if (spec.plot_axis.empty()) return {};
  const auto axis = std::find_if(spec.vary.begin(), spec.vary.end(),
                                 [&](const BenchAxis& a) { return a.key == spec.plot_axis; });
  std::vector<double> x;
  for (const auto& v : axis->values) x.push_back(std::stod(v));
  const auto groups = GroupResults(results, spec.plot_axis);
  std::vector<std::vector<double>> collisions, clearance;
  std::vector<std::string> labels;
  for (const auto& g : groups) {
    std::vector<double> c_sum(x.size(), 0.0), c_n(x.size(), 0.0), c_min(x.size(), INFINITY);
    for (const auto* r : g.results) {
      const std::string value = r->at("params").at(spec.plot_axis).get<std::string>();
      const auto k = static_cast<std::size_t>(
          std::find(axis->values.begin(), axis->values.end(), value) - axis->values.begin());
      if (k >= x.size()) continue;
      const double c = SummaryNumber(*r, "collisions");
      if (std::isfinite(c)) {
        c_sum[k] += c;
        c_n[k] += 1;
      }
      const double m = SummaryNumber(*r, "min_clearance_m");
      if (std::isfinite(m)) c_min[k] = std::min(c_min[k], m);
    }
    std::vector<double> mean(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) {
      mean[k] = c_n[k] > 0 ? c_sum[k] / c_n[k] : std::nan("");
      if (!std::isfinite(c_min[k])) c_min[k] = std::nan("");
    }
    collisions.push_back(mean);
    clearance.push_back(c_min);
    labels.push_back(JoinParams(g.params));
  }
  const cv::Mat top = DrawLinePlot(x, collisions, labels, {}, spec.plot_axis,
                                   "mean collisions per run", "collisions vs " + spec.plot_axis);
  const cv::Mat bottom = DrawLinePlot(x, clearance, labels, {}, spec.plot_axis,
                                      "lowest min clearance (m)",
                                      "lowest min clearance vs " + spec.plot_axis);
  cv::Mat both;
  cv::vconcat(top, bottom, both);
  return both;
}

void WriteBenchReport(const BenchSpec& spec, const std::vector<BenchResult>& results,
                      const fs::path& dir, const std::string& title) {
  std::string jsonl;
  for (const auto& r : results) jsonl += r.dump() + "\n";
  WriteFileAtomic(dir / "results.jsonl", jsonl);
  WriteFileAtomic(dir / "report.md", BenchReportMarkdown(spec, results, title));
  const cv::Mat plot = DrawBenchPlot(spec, results);
  if (!plot.empty()) WriteFileAtomic(dir / "plot.png", EncodePng(plot));
}

std::vector<BenchResult> ReadBenchResults(const std::vector<fs::path>& files) {
  std::map<std::size_t, BenchResult> by_index;
  for (const auto& file : files) {
    std::ifstream in(file);
    if (!in) throw std::runtime_error(fmt::format("{}: cannot read", file.string()));
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.empty()) continue;
      BenchResult r;
      try {
        r = nlohmann::ordered_json::parse(line);
      } catch (const nlohmann::json::exception& e) {
        throw std::runtime_error(fmt::format("{}:{}: not a JSON line: {}", file.string(), n, e.what()));
      }
      if (!r.contains("index") || !r.at("index").is_number_unsigned() || !r.contains("params")) {
        throw std::runtime_error(
            fmt::format("{}:{}: a result needs 'index' and 'params'", file.string(), n));
      }
      const auto index = r.at("index").get<std::size_t>();
      if (!by_index.emplace(index, std::move(r)).second) {
        throw std::runtime_error(
            fmt::format("{}:{}: run {} appears twice in the merged results", file.string(), n, index));
      }
    }
  }
  std::vector<BenchResult> out;
  for (auto& [i, r] : by_index) out.push_back(std::move(r));
  return out;
}

std::vector<BenchResult> RunBench(const BenchSpec& spec, const BenchOptions& options) {
  CheckNotFilesystemRoot(options.out_dir);
  if (options.jobs < 1) throw std::invalid_argument("--jobs: expected at least 1");
  const auto runs = SelectBenchShard(ExpandBenchRuns(spec), options.shard);
  fs::create_directories(options.out_dir / "runs");
  fs::create_directories(options.out_dir / "logs");

  std::map<std::size_t, BenchResult> done;
  std::vector<const BenchRun*> todo;
  for (const auto& run : runs) {
    const fs::path run_dir = options.out_dir / "runs" / RunDirName(run.index);
    const fs::path args_file = options.out_dir / "logs" / (RunDirName(run.index) + ".args");
    const std::string args = JoinArgs(BenchRunArguments(spec, run, run_dir));
    // Resume: the same arguments and a complete, uninterrupted summary.
    if (fs::is_regular_file(args_file) && ReadText(args_file) == args &&
        fs::is_regular_file(run_dir / "summary.json")) {
      BenchResult r = ResultOf(run, 0, run_dir, options.out_dir / "logs" / (RunDirName(run.index) + ".log"));
      if (r.contains("summary") && !r.at("summary").value("interrupted", true)) {
        done.emplace(run.index, std::move(r));
        continue;
      }
    }
    todo.push_back(&run);
  }

  ProgressBar bar("bench", options.progress);
  const std::size_t total = runs.size();
  auto update = [&] {
    bar.Update(total == 0 ? 1.0 : static_cast<double>(done.size()) / static_cast<double>(total),
               fmt::format("{} of {} runs", done.size(), total));
  };
  update();

  std::vector<Child> running;
  std::size_t next = 0;
  bool stopping = false;
  while (next < todo.size() || !running.empty()) {
    if (!stopping && options.should_stop && options.should_stop()) {
      stopping = true;
      for (const auto& c : running) ::kill(c.pid, SIGINT);  // children stop cleanly
    }
    while (!stopping && next < todo.size() && running.size() < options.jobs) {
      const BenchRun& run = *todo[next++];
      const std::string name = RunDirName(run.index);
      const fs::path run_dir = options.out_dir / "runs" / name;
      fs::remove_all(run_dir);
      const auto args = BenchRunArguments(spec, run, run_dir);
      WriteFileAtomic(options.out_dir / "logs" / (name + ".args"), JoinArgs(args));
      running.push_back({Spawn(options.exe, args, options.out_dir / "logs" / (name + ".log")), &run});
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid == 0 || (pid < 0 && errno == EINTR)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (pid < 0) throw std::runtime_error(fmt::format("bench: waitpid: {}", std::strerror(errno)));
    const auto it = std::find_if(running.begin(), running.end(),
                                 [&](const Child& c) { return c.pid == pid; });
    if (it == running.end()) continue;
    const BenchRun& run = *it->run;
    running.erase(it);
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    const std::string name = RunDirName(run.index);
    done.emplace(run.index, ResultOf(run, code, options.out_dir / "runs" / name,
                                     options.out_dir / "logs" / (name + ".log")));
    update();
  }
  bar.Finish();

  std::vector<BenchResult> results;
  for (auto& [i, r] : done) results.push_back(std::move(r));
  const std::string title =
      options.shard.count > 1
          ? fmt::format("wallflow bench, shard {}/{}", options.shard.index, options.shard.count)
          : std::string("wallflow bench");
  WriteBenchReport(spec, results, options.out_dir, title);
  return results;
}

}  // namespace wallflow::loop
