#pragma once
/// \file
/// `--config FILE` (YAML) and `key=value` overrides for every subcommand.
///
/// A config file is a YAML mapping whose keys are the subcommand's long option
/// names without the dashes (`speed: 2`, `flow-noise-rel: 0.116`; underscores
/// are read as dashes, nested mappings join their keys with '-'). Sequences
/// become comma-separated lists (`start: [1, 2, 90deg]`). Flags take true/false.
/// Precedence: config file < command-line options and `key=value` (the last
/// occurrence of an option wins, so options are declared with TakeLast).

#include <CLI/CLI.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace wallflow::loop {

/// One setting from a config file or a key=value argument.
struct ConfigEntry {
  std::string key;    ///< Option name without leading dashes, '_' normalised to '-'.
  std::string value;  ///< Scalar text; sequences joined with ','.
  std::string where;  ///< "file:line" or "argument 'k=v'", for error messages.
};

/// Reads a YAML config file. Throws std::runtime_error naming the file (and the
/// line) if it is missing, malformed, not a mapping, or holds a null value.
std::vector<ConfigEntry> ReadConfigFile(const std::string& path);

/// Rewrites the arguments that follow a subcommand's name into what CLI11
/// parses: the settings of `--config FILE` first (as --key=value), then the
/// given arguments with every `key=value` turned into `--key=value`. Keys that
/// are not long options of `sub` are rejected with std::invalid_argument naming
/// the key and where it came from (file:line or the argument).
std::vector<std::string> ExpandArguments(const CLI::App& sub, const std::vector<std::string>& args);

}  // namespace wallflow::loop
