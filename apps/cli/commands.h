#pragma once
/// \file
/// One registration function per subcommand; each file apps/cmd_<name>.cpp
/// defines one. A subcommand's callback throws on bad input; main prints the
/// message on one line and exits non-zero.

#include <CLI/CLI.hpp>
#include <string>
#include <string_view>

namespace wallflow::apps {

/// Registers the subcommand `name` with the conventions the commands share:
/// its --help text, written in the source as a raw string whose first and last
/// lines are empty (they are dropped); the last of a repeated option wins
/// unless `last_wins` is false; and, when `config` is given, --config FILE,
/// YAML option: value settings of lower precedence than the command line.
CLI::App* AddCommand(CLI::App& app, const std::string& name, std::string_view help,
                     std::string* config, bool last_wins = true);

void AddSimCommand(CLI::App& app);
void AddQCurveCommand(CLI::App& app);
void AddSenseCommand(CLI::App& app);
void AddFlowCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddVideoCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);
void AddTelemetryCommand(CLI::App& app);
void AddWorldsCommand(CLI::App& app);

}  // namespace wallflow::apps
