#pragma once
/// \file
/// `--controller 3d` for `wallflow sim` and `wallflow qcurve`: the 3D-only options are
/// added to the existing subcommand, and the returned function, called first in the
/// subcommand's callback, runs the 3D path (reading the shared options from the
/// subcommand) and returns true when --controller 3d was given, false otherwise
/// (the 2D path then runs as before).

#include <CLI/CLI.hpp>
#include <functional>

namespace wallflow::apps {

std::function<bool()> AddSim3DOptions(CLI::App* sim);
std::function<bool()> AddQCurve3DOptions(CLI::App* qcurve);

}  // namespace wallflow::apps
