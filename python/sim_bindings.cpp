// sim(**options): `wallflow sim` itself, run in this process with the keywords
// as its options (the command line's parsing, checks, defaults and outputs),
// its summary.json and trajectory.csv returned as a dict and numpy columns.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <signal.h>
#include <stdlib.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/cli/commands.h"
#include "apps/cli/config.h"
#include "apps/io/progress.h"
#include "python/bindings.h"

namespace wallflow::python {
namespace {

namespace fs = std::filesystem;

/// A keyword's value as the command line's text: True/False, numbers (shortest
/// round-trip repr), strings, sequences joined by ','.
std::string OptionText(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::int_>(value) || py::isinstance<py::float_>(value)) {
    return py::repr(value).cast<std::string>();
  }
  if (py::isinstance<py::sequence>(value)) {
    std::string joined;
    for (const auto& item : value) joined += (joined.empty() ? "" : ",") + OptionText(item);
    return joined;
  }
  throw std::invalid_argument("sim: cannot pass " + py::repr(value).cast<std::string>() +
                              " as an option value");
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// trajectory.csv's columns: float64 arrays, or str arrays for text columns (side).
py::dict ReadColumns(const fs::path& csv) {
  std::istringstream in(Slurp(csv));
  std::string line;
  std::vector<std::string> names;
  std::vector<py::list> columns;
  if (std::getline(in, line)) {
    std::stringstream header(line);
    for (std::string name; std::getline(header, name, ',');) names.push_back(name);
    columns.resize(names.size());
  }
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell;
    for (std::size_t c = 0; c < names.size() && std::getline(row, cell, ','); ++c) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end != cell.c_str() && *end == '\0') {
        columns[c].append(v);
      } else {
        columns[c].append(cell);
      }
    }
  }
  const auto numpy = py::module_::import("numpy");
  py::dict out;
  for (std::size_t c = 0; c < names.size(); ++c) out[py::str(names[c])] = numpy.attr("asarray")(columns[c]);
  return out;
}

/// Runs the sim subcommand on `args` (key=value). Returns false if SIGINT stopped it.
bool RunSimCommand(const std::vector<std::string>& args) {
  CLI::App app{"wallflow"};
  apps::AddSimCommand(app);
  CLI::App* sub = app.get_subcommand("sim");
  std::vector<std::string> argv = loop::ExpandArguments(*sub, args);
  argv.insert(argv.begin(), "sim");
  std::vector<std::string> reversed(argv.rbegin(), argv.rend());
  struct sigaction python_sigint {};
  sigaction(SIGINT, nullptr, &python_sigint);  // The run installs its own; Python's comes back.
  try {
    py::gil_scoped_release release;
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    sigaction(SIGINT, &python_sigint, nullptr);
    throw std::invalid_argument(e.what());
  } catch (...) {
    sigaction(SIGINT, &python_sigint, nullptr);
    throw;
  }
  sigaction(SIGINT, &python_sigint, nullptr);
  const bool interrupted = loop::SigintRequested();
  loop::SetSigintRequested(false);
  return !interrupted;
}

py::dict Sim(const py::kwargs& kwargs) {
  std::vector<std::string> args;
  std::string out;
  bool map_or_video = false;
  for (const auto& [k, v] : kwargs) {
    const std::string key = k.cast<std::string>();  // ExpandArguments reads '_' as '-'
    std::string option = key;
    std::replace(option.begin(), option.end(), '_', '-');
    const std::string value = OptionText(v);
    if (option == "out") out = value;
    if (option == "no-map" || option == "video") map_or_video = true;
    args.push_back(key + "=" + value);
  }
  fs::path scratch;
  if (out.empty()) {  // No out=: the outputs go to a temporary folder, removed after reading.
    std::string tmpl = (fs::temp_directory_path() / "wallflow-sim-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("sim: cannot make a temporary folder");
    scratch = tmpl;
    out = (scratch / "out").string();
    args.push_back("out=" + out);
    if (!map_or_video) args.push_back("no-map=true");
  }
  args.push_back("no-progress=true");
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code ec;
      if (!dir.empty()) fs::remove_all(dir, ec);
    }
  } cleanup{scratch};
  if (!RunSimCommand(args)) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  py::dict result;
  result["summary"] = py::module_::import("json").attr("loads")(Slurp(fs::path(out) / "summary.json"));
  result["trajectory"] = ReadColumns(fs::path(out) / "trajectory.csv");
  return result;
}

}  // namespace

void AddSim(py::module_& m) {
  m.def("sim", &Sim,
        "Fly `wallflow sim` with the keywords as its options (world=, sensor=, duration='60s',\n"
        "seed=, speed=, controller='3d', ...; underscores for dashes, True/False for flags; see\n"
        "`wallflow sim --help`). Returns {'summary': summary.json as a dict, 'trajectory':\n"
        "trajectory.csv as numpy arrays by column (its printed precision)}. With out=DIR the\n"
        "outputs stay there (map.png too); otherwise they go to a temporary folder, removed.\n"
        "Raises ValueError with the command line's message on a bad option; Ctrl-C stops the\n"
        "run and raises KeyboardInterrupt.");
}

}  // namespace wallflow::python
