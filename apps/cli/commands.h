#pragma once
/// \file
/// One registration function per subcommand; each file apps/cmd_<name>.cpp
/// defines one. A subcommand's callback throws on bad input; main prints the
/// message on one line and exits non-zero.

#include <CLI/CLI.hpp>

namespace wallflow::apps {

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
