// The `wallflow` command line: registers the subcommands, applies --config
// files and key=value overrides, dispatches, and turns any exception into one
// line on stderr and a non-zero exit.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "apps/cli/commands.h"
#include "apps/cli/config.h"
#include "apps/io/outputs.h"

int main(int argc, char** argv) {
  CLI::App app{
      "wallflow: wall and terrain following by wide-field integration of optic flow.\n"
      "Every subcommand takes --config FILE (YAML: option: value) and key=value overrides;\n"
      "command-line options win over the file. Units are SI; angles take a 'deg' suffix or\n"
      "multiples of pi (3pi/2); durations take s, min, h (90s, 20min, 12h).\n"
      "Try: wallflow sim --help"};
  app.require_subcommand(1);
  wallflow::apps::AddSimCommand(app);
  wallflow::apps::AddQCurveCommand(app);
  wallflow::apps::AddSenseCommand(app);
  wallflow::apps::AddFlowCommand(app);
  wallflow::apps::AddRenderCommand(app);
  wallflow::apps::AddVideoCommand(app);
  wallflow::apps::AddBenchCommand(app);
  wallflow::apps::AddTelemetryCommand(app);
  wallflow::apps::AddWorldsCommand(app);
  for (CLI::App* sub : app.get_subcommands({})) {
    if (sub->get_name() == "bench") continue;  // bench resumes into its --out (docs/cli.md)
    sub->add_flag_callback(
        "--force", [] { wallflow::loop::SetForceOutputs(true); },
        "Write into an --out folder that exists and is not empty (files of the same name are "
        "replaced)");
  }

  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    // Expand --config and key=value for the subcommand named first.
    std::size_t sub_index = args.size();
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (!args[i].empty() && args[i][0] != '-') {
        sub_index = i;
        break;
      }
    }
    if (sub_index < args.size()) {
      CLI::App* sub = nullptr;
      for (CLI::App* candidate : app.get_subcommands({})) {
        if (candidate->get_name() == args[sub_index]) sub = candidate;
      }
      if (sub != nullptr) {
        std::vector<std::string> rest(args.begin() + static_cast<std::ptrdiff_t>(sub_index) + 1,
                                      args.end());
        rest = wallflow::loop::ExpandArguments(*sub, rest);
        args.resize(sub_index + 1);
        args.insert(args.end(), rest.begin(), rest.end());
      }
    }
    // CLI11 parses a reversed vector of arguments.
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() != 0) {
      std::fprintf(stderr, "wallflow: error: %s\n", e.what());
      return e.get_exit_code();
    }
    return app.exit(e);  // --help
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wallflow: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
