// The `wallflow` command line: parses arguments, dispatches to a subcommand,
// turns any exception into one line on stderr and a non-zero exit.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  CLI::App app{"wallflow: wall and terrain following by wide-field integration of optic flow"};
  app.require_subcommand(1);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wallflow: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
